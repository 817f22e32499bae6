// dffd_io: writing a mesh back into the file it was read from (ReadOptions::keep_source): the
// OBJ's lines and the PLY's header and values around new positions, with the normals
// recomputed; and an OBJ's texture mapping (dffd/io/mesh.h).
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>

#include "dffd/io/file.h"
#include "mesh_format.h"
#include "source.h"

namespace dffd_io {
namespace source {

namespace {

using text::num;

void cross_of(const double* xyz, const uint32_t* f, double out[3]) {
    const double* a = xyz + 3 * static_cast<size_t>(f[0]);
    const double* b = xyz + 3 * static_cast<size_t>(f[1]);
    const double* c = xyz + 3 * static_cast<size_t>(f[2]);
    const double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    out[0] = e1[1] * e2[2] - e1[2] * e2[1];
    out[1] = e1[2] * e2[0] - e1[0] * e2[2];
    out[2] = e1[0] * e2[1] - e1[1] * e2[0];
}

// The unit vector of s into out; false when s has no length (or is not finite).
bool unit(const double* s, double out[3]) {
    const double len = std::sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
    if (!(len > 0) || !std::isfinite(len)) return false;
    for (int k = 0; k < 3; ++k) out[k] = s[k] / len;
    return true;
}

// Copies text[from, to) with the CRs that end a line (every CR of a run followed by LF) dropped,
// so that what is written reads back to the same text.
void copy_lf(OutputFile& w, const std::string& text, size_t from, size_t to) {
    while (from < to) {
        const void* cr = std::memchr(text.data() + from, '\r', to - from);
        const size_t at = cr ? static_cast<size_t>(static_cast<const char*>(cr) - text.data()) : to;
        w.put(text.data() + from, at - from);
        if (at >= to) break;
        size_t run = at;
        while (run < text.size() && text[run] == '\r') ++run;
        const size_t stop = run < to ? run : to;
        if (!(run < text.size() && text[run] == '\n'))
            for (size_t k = at; k < stop; ++k) w.put("\r", 1);  // CRs inside a line stay
        from = stop;
    }
}

void put_three(OutputFile& w, const char* key, const double v[3]) {
    w.need(3 * 32 + 8);
    char* p = w.cur();
    for (const char* k = key; *k; ++k) *p++ = *k;
    for (int k = 0; k < 3; ++k) {
        *p++ = ' ';
        p = mesh::put_double(p, v[k]);
    }
    w.advance(p);
}

// PLY value output.
enum : uint8_t { I8, U8, I16, U16, I32, U32, F32, F64 };
const char* const kTypeNames[] = {"char", "uchar", "short", "ushort", "int", "uint", "float", "double"};
const size_t kTypeSizes[] = {1, 1, 2, 2, 4, 4, 4, 8};
const char* kSlots6(int r) {
    static const char* const names[6] = {"x", "y", "z", "nx", "ny", "nz"};
    return names[r];
}

void put_value(OutputFile& w, double v, uint8_t type, MeshSource::Encoding enc, bool first) {
    w.need(40);
    char* p = w.cur();
    if (enc == MeshSource::Encoding::Ascii) {
        if (!first) *p++ = ' ';
        if (type == F64)
            p = mesh::put_double(p, v);
        else if (type == F32)
            p = std::to_chars(p, p + 32, static_cast<float>(v)).ptr;
        else
            p = std::to_chars(p, p + 24, static_cast<long long>(v)).ptr;
        w.advance(p);
        return;
    }
    uint64_t u = 0;
    if (type == F64) {
        std::memcpy(&u, &v, 8);
    } else if (type == F32) {
        const float f = static_cast<float>(v);
        uint32_t b;
        std::memcpy(&b, &f, 4);
        u = b;
    } else {
        u = static_cast<uint64_t>(static_cast<long long>(v));
    }
    const size_t n = kTypeSizes[type];
    for (size_t i = 0; i < n; ++i) {
        const size_t shift = enc == MeshSource::Encoding::LE ? i : n - 1 - i;
        p[i] = static_cast<char>(static_cast<unsigned char>((u >> (8 * shift)) & 0xFF));
    }
    w.advance(p + n);
}

}  // namespace

uint64_t hash_triangles(const std::vector<uint32_t>& tri) {
    uint64_t h = 1469598103934665603ull;  // FNV-1a
    for (uint32_t v : tri)
        for (int k = 0; k < 4; ++k) {
            h ^= (v >> (8 * k)) & 0xFF;
            h *= 1099511628211ull;
        }
    return h;
}

void normal_sums(const Mesh& m, std::vector<double>& sums) {
    sums.assign(m.xyz.size(), 0.0);
    for (size_t t = 0; t + 2 < m.tri.size(); t += 3) {
        double c[3];
        cross_of(m.xyz.data(), &m.tri[t], c);
        for (int k = 0; k < 3; ++k)
            for (int j = 0; j < 3; ++j) sums[3 * static_cast<size_t>(m.tri[t + k]) + j] += c[j];
    }
}

bool matches(const std::string& path, const Mesh& m, const MeshSource& s, std::string& err) {
    if (m.vertex_count() == s.vertices && m.triangle_count() == s.triangles && hash_triangles(m.tri) == s.tri_hash)
        return true;
    err = text::message(path, text::Where::file(),
                        "refusing to write: the mesh's attributes were read with " + num(s.vertices) + " vertices and " +
                            num(s.triangles) + " triangles, and the mesh (" + num(m.vertex_count()) + " vertices, " +
                            num(m.triangle_count()) + " triangles) is not that mesh moved");
    return false;
}

bool write_obj_source(const std::string& path, const Mesh& m, const MeshSource& s, std::string& err) {
    // The vn lines: the unit sum of the cross products of the triangles referring to each.
    const size_t nvn = s.vn.size();
    std::vector<double> acc(3 * nvn, 0.0);
    for (size_t t = 0; t < m.triangle_count() && 3 * t + 2 < s.corner_vn.size(); ++t) {
        double c[3];
        cross_of(m.xyz.data(), &m.tri[3 * t], c);
        const int64_t* cv = &s.corner_vn[3 * t];
        for (int k = 0; k < 3; ++k) {
            if (cv[k] < 0 || static_cast<size_t>(cv[k]) >= nvn) continue;
            if ((k >= 1 && cv[k] == cv[0]) || (k == 2 && cv[2] == cv[1])) continue;  // once per triangle
            for (int j = 0; j < 3; ++j) acc[3 * static_cast<size_t>(cv[k]) + j] += c[j];
        }
    }
    OutputFile w;
    if (!w.open(path, err)) return false;
    size_t pos = 0, iv = 0, in = 0;
    while (iv < s.v.size() || in < s.vn.size()) {
        const bool take_v = in >= s.vn.size() || (iv < s.v.size() && s.v[iv].begin < s.vn[in].begin);
        const MeshSource::Span& sp = take_v ? s.v[iv] : s.vn[in];
        if (!sp.ok) {  // written as it was
            ++(take_v ? iv : in);
            continue;
        }
        copy_lf(w, s.text, pos, sp.begin);
        if (take_v) {
            put_three(w, "v", &m.xyz[3 * iv]);
            ++iv;
        } else {
            double n[3];
            if (unit(&acc[3 * in], n))
                put_three(w, "vn", n);
            else
                copy_lf(w, s.text, sp.begin, sp.tail);
            ++in;
        }
        pos = sp.tail;
    }
    copy_lf(w, s.text, pos, s.text.size());
    return w.commit(err);
}

bool write_ply_source(const std::string& path, const Mesh& m, const MeshSource& s, const WriteOptions& o,
                      std::string& err) {
    MeshSource::Encoding enc = s.encoding;
    if (o.ply_encoding == WriteOptions::Encoding::Ascii) enc = MeshSource::Encoding::Ascii;
    if (o.ply_encoding == WriteOptions::Encoding::Binary && enc == MeshSource::Encoding::Ascii)
        enc = MeshSource::Encoding::LE;
    const int precision = o.ply_precision == WriteOptions::Precision::Float    ? F32
                          : o.ply_precision == WriteOptions::Precision::Double ? F64
                                                                               : -1;
    // The vertex properties' types as written.
    std::vector<uint8_t> vtype;
    if (s.vertex >= 0)
        for (const MeshSource::Prop& p : s.elems[static_cast<size_t>(s.vertex)].props) vtype.push_back(p.type);
    int role_of_prop[6];
    for (int r = 0; r < 6; ++r) {
        role_of_prop[r] = s.slot[r];
        if (s.slot[r] < 0) continue;
        uint8_t& t = vtype[static_cast<size_t>(s.slot[r])];
        if (precision >= 0)
            t = static_cast<uint8_t>(precision);
        else if (t != F32 && t != F64)
            t = F64;  // an integer coordinate or normal cannot hold a moved one
    }
    // A position a float coordinate cannot hold is refused before anything is written.
    for (int r = 0; r < 3; ++r) {
        if (s.slot[r] < 0 || vtype[static_cast<size_t>(s.slot[r])] != F32) continue;
        for (size_t i = static_cast<size_t>(r); i < m.xyz.size(); i += 3)
            if (std::fabs(m.xyz[i]) > static_cast<double>(std::numeric_limits<float>::max())) {
                err = text::message(path, text::Where::file(),
                                    "refusing to write: vertex " + num(i / 3) +
                                        " has a coordinate beyond the float range of this PLY's x, y, z "
                                        "(write them as double: --ply-precision double)");
                return false;
            }
    }
    const bool normals = s.slot[3] >= 0;
    std::vector<double> sums;
    if (normals) normal_sums(m, sums);

    OutputFile w;
    if (!w.open(path, err)) return false;
    w.put("ply\n");
    for (size_t i = 0; i < s.header.size(); ++i) {
        const int role = s.header_role[i];
        if (role == -2) {
            w.put(std::string("format ") +
                  (enc == MeshSource::Encoding::Ascii ? "ascii"
                   : enc == MeshSource::Encoding::LE  ? "binary_little_endian"
                                                      : "binary_big_endian") +
                  " 1.0\n");
        } else if (role >= 0) {
            w.put(std::string("property ") + kTypeNames[vtype[static_cast<size_t>(role_of_prop[role])]] + " " +
                  kSlots6(role) + "\n");
        } else {
            w.put(s.header[i] + "\n");
        }
    }
    w.put("end_header\n");
    const bool ascii = enc == MeshSource::Encoding::Ascii;
    for (size_t ei = 0; ei < s.elems.size(); ++ei) {
        const MeshSource::Elem& el = s.elems[ei];
        const bool is_vertex = static_cast<int>(ei) == s.vertex;
        size_t at = 0;
        for (uint64_t i = 0; i < el.count; ++i) {
            double nrm[3] = {0, 0, 0};
            const bool have_n = is_vertex && normals && unit(&sums[3 * i], nrm);
            bool first = true;
            for (size_t j = 0; j < el.props.size(); ++j) {
                const MeshSource::Prop& pr = el.props[j];
                if (at >= el.values.size()) break;  // cannot happen: the reader gathered every value
                if (!pr.list) {
                    double v = el.values[at++];
                    uint8_t type = pr.type;
                    if (is_vertex) {
                        type = vtype[j];
                        for (int r = 0; r < 3; ++r)
                            if (s.slot[r] == static_cast<int>(j)) v = m.xyz[3 * i + static_cast<size_t>(r)];
                        for (int r = 3; r < 6 && have_n; ++r)
                            if (s.slot[r] == static_cast<int>(j)) v = nrm[r - 3];
                    }
                    put_value(w, v, type, enc, first);
                    first = false;
                    continue;
                }
                const double k = el.values[at++];
                put_value(w, k, pr.count, enc, first);
                first = false;
                for (long long q = 0; q < static_cast<long long>(k) && at < el.values.size(); ++q)
                    put_value(w, el.values[at++], pr.type, enc, false);
            }
            if (ascii) w.put("\n", 1);
        }
    }
    return w.commit(err);
}

}  // namespace source

bool obj_texture(const Mesh& m, const std::string& obj_path, ObjTexture& out, std::string& err) {
    out = ObjTexture();
    const MeshSource* s = m.attributes.source.get();
    if (!s || s->kind != MeshSource::Kind::Obj || s->vt.empty() || s->mtllibs.empty()) return true;
    if (!source::matches(obj_path, m, *s, err)) return false;
    const size_t slash = obj_path.find_last_of('/');
    const std::string dir = slash == std::string::npos ? "" : obj_path.substr(0, slash + 1);
    // Each material's map_Kd, from the libraries in order (the first definition wins).
    std::vector<std::string> map(s->materials.size());
    std::vector<bool> defined(s->materials.size(), false);
    for (const std::string& lib : s->mtllibs) {
        const std::string lib_path = !lib.empty() && lib[0] == '/' ? lib : dir + lib;
        FileBytes f;
        if (!read_file(lib_path, f, err)) return false;
        const size_t ls = lib_path.find_last_of('/');
        const std::string lib_dir = ls == std::string::npos ? "" : lib_path.substr(0, ls + 1);
        const text::Report report{lib_path, err};
        text::Lines lines(f.chars() + text::bom_size(f.chars(), f.size()), f.chars() + f.size(), 0,
                          text::Check::Text, &report);
        const char *b = nullptr, *e = nullptr;
        int current = -1;
        while (lines.next_content(b, e)) {
            const char* p = b;
            text::Tok k, t, last;
            if (!text::next_tok(p, e, k)) continue;
            if (k.is("newmtl")) {
                if (!text::next_tok(p, e, t)) return report.line(lines.line(), "newmtl without a name");
                current = -1;
                for (size_t i = 0; i < s->materials.size(); ++i)
                    if (!defined[i] && t.is(s->materials[i].c_str())) current = static_cast<int>(i);
                if (current >= 0) defined[static_cast<size_t>(current)] = true;
            } else if (k.is("map_Kd") && current >= 0) {
                while (text::next_tok(p, e, t)) last = t;  // options first, the file name last
                if (!last.b) return report.line(lines.line(), "map_Kd without a file name");
                const std::string name = last.str();
                map[static_cast<size_t>(current)] = !name.empty() && name[0] == '/' ? name : lib_dir + name;
            }
        }
        if (lines.bad()) return false;
    }
    // Materials with a map, in order.
    std::vector<int32_t> index(s->materials.size(), -1);
    for (size_t i = 0; i < map.size(); ++i)
        if (!map[i].empty()) {
            index[i] = static_cast<int32_t>(out.maps.size());
            out.maps.push_back(map[i]);
            out.names.push_back(s->materials[i]);
        }
    if (out.maps.empty()) return true;
    const size_t nt = m.triangle_count();
    const double nan = std::numeric_limits<double>::quiet_NaN();
    out.uv.assign(6 * nt, nan);
    out.material.assign(nt, -1);
    for (size_t t = 0; t < nt; ++t) {
        const int32_t mat = t < s->tri_material.size() ? s->tri_material[t] : -1;
        out.material[t] = mat >= 0 ? index[static_cast<size_t>(mat)] : -1;
        for (int k = 0; k < 3 && 3 * t + 2 < s->corner_vt.size(); ++k) {
            const int64_t vt = s->corner_vt[3 * t + static_cast<size_t>(k)];
            if (vt < 0 || static_cast<size_t>(2 * vt + 1) >= s->vt.size()) continue;
            out.uv[6 * t + 2 * static_cast<size_t>(k)] = s->vt[2 * static_cast<size_t>(vt)];
            out.uv[6 * t + 2 * static_cast<size_t>(k) + 1] = s->vt[2 * static_cast<size_t>(vt) + 1];
        }
    }
    return true;
}

}  // namespace dffd_io

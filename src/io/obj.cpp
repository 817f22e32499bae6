// dffd_io: Wavefront OBJ, reader and writer (dffd/io/mesh.h).
#include <cstring>
#include <limits>
#include <memory>

#include "dffd/io/file.h"
#include "mesh_format.h"
#include "source.h"

namespace dffd_io {

namespace {

using text::Num;
using text::snum;
using text::Tok;

bool ignored_keyword(const Tok& k) {
    static const char* const ignored[] = {
        "vt",       "vn",         "vp",        "g",    "o",      "s",      "usemtl", "mtllib",
        "l",        "p",          "cstype",    "deg",  "bmat",   "step",   "curv",   "curv2",
        "surf",     "parm",       "trim",      "hole", "scrv",   "sp",     "end",    "con",
        "mg",       "ctech",      "stech",     "lod",  "maplib", "usemap", "bevel",  "c_interp",
        "d_interp", "shadow_obj", "trace_obj", "call", "csh"};
    for (const char* s : ignored)
        if (k.is(s)) return true;
    return false;
}

// "a", "a/b", "a/b/c", "a//c": returns the vertex index in `a`; b and c must be integers or empty
// (0 in bc[] when absent).
bool face_ref(const Tok& t, long long& a, long long bc[2]) {
    bc[0] = bc[1] = 0;
    const char* slash = static_cast<const char*>(std::memchr(t.b, '/', t.size()));
    const char* ae = slash ? slash : t.e;
    if (!text::parse_int(t.b, ae, a)) return false;
    if (!slash) return true;
    const char* p = slash;
    for (int part = 0; part < 2 && p < t.e; ++part) {
        if (*p != '/') return false;
        ++p;
        const char* q = p;
        while (q < t.e && *q != '/') ++q;
        if (q > p && !text::parse_int(p, q, bc[part])) return false;
        p = q;
    }
    return p == t.e;
}

// What a read with ReadOptions::keep_source gathers besides the mesh (null when not keeping).
struct Keep {
    const char* body = nullptr;  // the text the spans are offsets into
    MeshSource src;
    bool extras = false;  // anything but plain "v x y z" and "f a b c" lines
    int32_t material = -1;
    size_t offset(const char* p) const { return static_cast<size_t>(p - body); }
};

// Three numbers after a keyword at `key`: the span of the line up to them, for the writer.
MeshSource::Span three_numbers(const char* key, const char* p, const char* e, const Keep& keep, double out[3]) {
    MeshSource::Span s;
    s.begin = keep.offset(key);
    Tok t;
    for (int i = 0; i < 3; ++i) {
        Num r;
        if (!text::next_real(p, e, t, out[i], r) || r != Num::Ok) {
            s.ok = false;
            return s;
        }
    }
    s.tail = keep.offset(t.e);
    return s;
}

bool vertex(const char* key, const char* p, const char* e, size_t line, const text::Report& report, Mesh& m,
            Keep* keep) {
    double c[3];
    Tok t;
    for (int i = 0; i < 3; ++i) {
        Num r;
        if (!text::next_real(p, e, t, c[i], r))
            return report.line(line,
                               "expected 3 coordinates after 'v', got " + text::num(static_cast<uint64_t>(i)));
        if (r == Num::Bad) return report.line(line, "expected 3 coordinates after 'v', got " + t.q());
        if (r != Num::Ok) return report.line(line, mesh::coord_problem(r, t));
    }
    if (keep) {
        MeshSource::Span sp;
        sp.begin = keep->offset(key);
        sp.tail = keep->offset(t.e);
        keep->src.v.push_back(sp);
    }
    while (text::next_tok(p, e, t)) {  // optional w or vertex colour: must be numbers, ignored
        if (!text::is_number(t)) return report.line(line, "unexpected " + t.q() + " after vertex coordinates");
        if (keep) keep->extras = true;
    }
    if (m.xyz.size() / 3 >= std::numeric_limits<uint32_t>::max()) return report.line(line, "too many vertices");
    m.xyz.insert(m.xyz.end(), c, c + 3);
    return true;
}

// A 1-based (or negative, relative) OBJ index of a list of `count` into 0-based, or -1 when
// absent (0) or out of range.
int64_t resolve(long long i, size_t count) {
    const long long n = static_cast<long long>(count);
    if (i > 0 && i <= n) return i - 1;
    if (i < 0 && i >= -n) return n + i;
    return -1;
}

bool face(const char* p, const char* e, size_t line, const text::Report& report, Mesh& m, Keep* keep) {
    const long long nv = static_cast<long long>(m.xyz.size() / 3);
    mesh::Fan fan(m.tri);
    Tok t;
    long long a;
    bool plain;
    int64_t vt0 = -1, vn0 = -1, vt_prev = -1, vn_prev = -1;
    while (text::next_int(p, e, t, a, plain)) {
        long long bc[2] = {0, 0};
        if (!plain) {  // "a/b/c" and the like, or garbage
            while (p < e && !text::is_space(*p)) ++p;
            t.e = p;
            if (!face_ref(t, a, bc)) return report.line(line, "bad face vertex " + t.q());
            if (keep) keep->extras = true;
        }
        long long idx;
        if (a == 0) return report.line(line, "face index 0 is invalid (OBJ indices start at 1)");
        if (nv == 0)
            return report.line(line,
                               "face index " + snum(a) + " out of range (no vertices defined before this face)");
        if (a > 0) {
            if (a > nv) return report.line(line, "face index " + snum(a) + " out of range (1.." + snum(nv) + ")");
            idx = a - 1;
        } else {
            if (a < -nv)
                return report.line(line, "face index " + snum(a) + " out of range (-" + snum(nv) + "..-1)");
            idx = nv + a;
        }
        if (keep) {  // the corners' vt and vn, fanned as the positions are
            const int64_t vt = resolve(bc[0], keep->src.vt.size() / 2), vn = resolve(bc[1], keep->src.vn.size());
            if (fan.corners() == 0) {
                vt0 = vt;
                vn0 = vn;
            } else if (fan.corners() >= 2) {
                const int64_t cvt[3] = {vt0, vt_prev, vt}, cvn[3] = {vn0, vn_prev, vn};
                keep->src.corner_vt.insert(keep->src.corner_vt.end(), cvt, cvt + 3);
                keep->src.corner_vn.insert(keep->src.corner_vn.end(), cvn, cvn + 3);
            }
            vt_prev = vt;
            vn_prev = vn;
        }
        fan.add(static_cast<uint32_t>(idx));
    }
    if (fan.corners() < 3)
        return report.line(line, "face with " + text::num(fan.corners()) + " vertices (need at least 3)");
    if (keep) {
        if (fan.corners() != 3) keep->extras = true;
        keep->src.tri_material.resize(m.tri.size() / 3, keep->material);
    }
    return true;
}

// The statements a keep_source read records (vt, vn, usemtl, mtllib); every other line is kept
// as text.
void keep_statement(const Tok& k, const char* p, const char* e, Keep& keep) {
    keep.extras = true;
    if (k.is("vn")) {
        double n[3];
        keep.src.vn.push_back(three_numbers(k.b, p, e, keep, n));
    } else if (k.is("vt")) {
        double uv[2] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
        Tok t;
        Num r;
        double x;
        for (int i = 0; i < 2 && text::next_real(p, e, t, x, r); ++i)
            if (r == Num::Ok) uv[i] = x;
        keep.src.vt.insert(keep.src.vt.end(), uv, uv + 2);
    } else if (k.is("usemtl")) {
        Tok t;
        std::string name;
        if (text::next_tok(p, e, t)) name = t.str();
        int32_t found = -1;
        for (size_t i = 0; i < keep.src.materials.size(); ++i)
            if (keep.src.materials[i] == name) found = static_cast<int32_t>(i);
        if (found < 0) {
            found = static_cast<int32_t>(keep.src.materials.size());
            keep.src.materials.push_back(name);
        }
        keep.material = found;
    } else if (k.is("mtllib")) {
        Tok t;
        while (text::next_tok(p, e, t)) keep.src.mtllibs.push_back(t.str());
    }
}

bool parse_impl(const char* d, size_t n, const std::string& name, const ReadOptions& options, Mesh& m,
                std::string& err) {
    const text::Report report{name, err};
    const char* body;
    if (!mesh::text_body(d, n, report, body)) return false;
    std::unique_ptr<Keep> keep;
    if (options.keep_source) {
        keep.reset(new Keep);
        keep->body = body;
    }
    text::Lines lines(body, d + n, 0, text::Check::Text, &report);
    const char *b = nullptr, *e = nullptr;
    while (lines.next(b, e)) {
        const char* full = e;
        e = text::strip_comment(b, e);
        if (keep && e != full) keep->extras = true;  // a comment
        const char* p = b;
        Tok k;
        if (!text::next_tok(p, e, k)) continue;
        if (k.is("v")) {
            if (!vertex(k.b, p, e, lines.line(), report, m, keep.get())) return false;
        } else if (k.is("f")) {
            if (!face(p, e, lines.line(), report, m, keep.get())) return false;
        } else if (!ignored_keyword(k)) {
            return report.line(lines.line(), "unknown keyword " + k.q());
        } else if (keep) {
            keep_statement(k, p, e, *keep);
        }
    }
    if (!mesh::text_end(lines, report, m)) return false;
    if (keep && keep->extras) {
        MeshSource& s = keep->src;
        s.kind = MeshSource::Kind::Obj;
        s.text.assign(body, d + n);
        s.vertices = m.vertex_count();
        s.triangles = m.triangle_count();
        s.tri_hash = source::hash_triangles(m.tri);
        s.tri_material.resize(m.triangle_count(), -1);
        m.attributes.source = std::make_shared<const MeshSource>(std::move(s));
    }
    return true;
}

// An OBJ statement first.
bool sniff(const char* d, size_t n) {
    static const char* const keywords[] = {"v", "vt", "vn", "f", "g", "o", "s", "usemtl", "mtllib"};
    Tok t;
    if (!mesh::first_token(d, n, t)) return false;
    for (const char* k : keywords)
        if (t.is(k)) return true;
    return false;
}

bool write_impl(const std::string& path, const Mesh& m, std::string& err) {
    if (!mesh::check_writable(path, m, err)) return false;
    const MeshSource* src = m.attributes.source.get();
    if (src && src->kind == MeshSource::Kind::Obj) {
        if (!source::matches(path, m, *src, err)) return false;
        return source::write_obj_source(path, m, *src, err);
    }
    OutputFile w;
    if (!w.open(path, err)) return false;
    w.put("# dffd mesh: " + text::num(m.vertex_count()) + " vertices, " + text::num(m.triangle_count()) +
          " triangles\n");
    for (size_t i = 0; i < m.xyz.size(); i += 3) {
        w.need(3 * 32 + 8);
        char* p = w.cur();
        *p++ = 'v';
        for (int k = 0; k < 3; ++k) {
            *p++ = ' ';
            p = mesh::put_double(p, m.xyz[i + k]);
        }
        *p++ = '\n';
        w.advance(p);
    }
    for (size_t i = 0; i < m.tri.size(); i += 3) {
        w.need(3 * 24 + 8);
        char* p = w.cur();
        *p++ = 'f';
        for (int k = 0; k < 3; ++k) {
            *p++ = ' ';
            p = mesh::put_uint(p, static_cast<uint64_t>(m.tri[i + k]) + 1);
        }
        *p++ = '\n';
        w.advance(p);
    }
    return w.commit(err);
}

const char* const kExtensions[] = {"obj", nullptr};

}  // namespace

bool write_obj(const std::string& path, const Mesh& m, std::string& err) {
    return mesh::guard_write(path, err, [&] { return write_impl(path, m, err); });
}

extern const MeshFormat kObjFormat = {"OBJ", kExtensions, true, false, sniff, parse_impl, write_obj};

bool parse_obj(const char* data, size_t size, const std::string& name, Mesh& out, std::string& err) {
    return parse_mesh(kObjFormat, data, size, name, ReadOptions(), out, err);
}

}  // namespace dffd_io

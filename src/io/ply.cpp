// dffd_io: PLY (ascii and binary, either byte order), reader and writer, geometry and vertex
// colours: one header parser and one type table (dffd/io/mesh.h).
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "dffd/io/file.h"
#include "mesh_format.h"
#include "source.h"

namespace dffd_io {

namespace {

using text::num;
using text::Num;
using text::snum;
using text::Tok;
using u8 = unsigned char;

// ---------------------------------------------------------------------------------------------
// Types

enum class PT : uint8_t { I8, U8, I16, U16, I32, U32, F32, F64 };

struct TypeInfo {
    const char* name;
    const char* alias;
    size_t size;
    bool integer;
    long long lo, hi;  // the range of an integer type
};

// In PT's order.
const TypeInfo kTypes[] = {{"char", "int8", 1, true, -128, 127},
                           {"uchar", "uint8", 1, true, 0, 255},
                           {"short", "int16", 2, true, -32768, 32767},
                           {"ushort", "uint16", 2, true, 0, 65535},
                           {"int", "int32", 4, true, -2147483648LL, 2147483647LL},
                           {"uint", "uint32", 4, true, 0, 4294967295LL},
                           {"float", "float32", 4, false, 0, 0},
                           {"double", "float64", 8, false, 0, 0}};

const TypeInfo& info(PT t) { return kTypes[static_cast<size_t>(t)]; }

bool parse_type(const Tok& t, PT& out) {
    for (size_t i = 0; i < sizeof kTypes / sizeof kTypes[0]; ++i)
        if (t.is(kTypes[i].name) || t.is(kTypes[i].alias)) {
            out = static_cast<PT>(i);
            return true;
        }
    return false;
}

// Binary loads: explicit byte assembly, so the code does not depend on the host's byte order.
inline uint64_t load_u(const u8* p, size_t n, bool big) {
    uint64_t v = 0;
    if (big)
        for (size_t i = 0; i < n; ++i) v = (v << 8) | p[i];
    else
        for (size_t i = n; i-- > 0;) v = (v << 8) | p[i];
    return v;
}

inline long long load_int(const u8* p, PT t, bool big) {
    const uint64_t u = load_u(p, info(t).size, big);
    switch (t) {
        case PT::I8: return static_cast<int8_t>(static_cast<uint8_t>(u));
        case PT::I16: return static_cast<int16_t>(static_cast<uint16_t>(u));
        case PT::I32: return static_cast<int32_t>(static_cast<uint32_t>(u));
        default: return static_cast<long long>(u);
    }
}

inline double load_real(const u8* p, PT t, bool big) {
    if (t == PT::F32) {
        const uint32_t u = static_cast<uint32_t>(load_u(p, 4, big));
        float f;
        std::memcpy(&f, &u, 4);
        return static_cast<double>(f);
    }
    if (t == PT::F64) {
        const uint64_t u = load_u(p, 8, big);
        double v;
        std::memcpy(&v, &u, 8);
        return v;
    }
    return static_cast<double>(load_int(p, t, big));
}

// ---------------------------------------------------------------------------------------------
// Header

struct Prop {
    std::string name;
    bool list = false;
    PT type = PT::F32;  // item type for lists
    PT count = PT::U8;  // count type for lists
    size_t line = 0;
};

struct Elem {
    std::string name;
    uint64_t count = 0;
    size_t line = 0;
    std::vector<Prop> props;
    size_t min_bin() const {  // fewest bytes one binary instance can take
        size_t s = 0;
        for (const Prop& p : props) s += info(p.list ? p.count : p.type).size;
        return s;
    }
    bool all_scalar() const {
        for (const Prop& p : props)
            if (p.list) return false;
        return true;
    }
};

enum class Fmt { None, Ascii, LE, BE };

const char* const kAxes[3] = {"x", "y", "z"};
const char* const kColours[3] = {"red", "green", "blue"};

struct Header {
    Fmt fmt = Fmt::None;
    std::vector<Elem> elems;
    size_t data = 0;   // offset of the first data byte
    size_t lines = 0;  // header lines (the ascii body starts at line lines+1)
    int vertex = -1, face = -1;
    int vx[3] = {-1, -1, -1};
    int findex = -1;
    int colour[3] = {-1, -1, -1};  // with ReadOptions::vertex_colors and all three present
    bool colours() const { return colour[0] >= 0; }
    // The axis (0..2) vertex property j holds, or -1; the same for the colours.
    int axis_of(size_t j) const { return slot(vx, j); }
    int colour_of(size_t j) const { return slot(colour, j); }
    static int slot(const int (&s)[3], size_t j) {
        for (int a = 0; a < 3; ++a)
            if (s[a] == static_cast<int>(j)) return a;
        return -1;
    }
};

// One header statement after the first line: false with the report's err set.
bool statement(const char* p, const char* e, size_t line, const text::Report& report, Header& h, bool& ended) {
    Tok k, t;
    if (!text::next_tok(p, e, k)) return true;
    if (k.is("comment") || k.is("obj_info")) return true;
    if (k.is("end_header")) {
        if (text::next_tok(p, e, t)) return report.line(line, "unexpected " + t.q() + " after end_header");
        ended = true;
        return true;
    }
    if (k.is("format")) {
        if (h.fmt != Fmt::None) return report.line(line, "second 'format' line");
        if (!text::next_tok(p, e, t)) return report.line(line, "format line without a format");
        if (t.is("ascii"))
            h.fmt = Fmt::Ascii;
        else if (t.is("binary_little_endian"))
            h.fmt = Fmt::LE;
        else if (t.is("binary_big_endian"))
            h.fmt = Fmt::BE;
        else
            return report.line(line, "unknown PLY format " + t.q());
        double ver;
        if (!text::next_tok(p, e, t) || text::parse_real(t.b, t.e, ver) != Num::Ok || ver != 1.0)
            return report.line(line, "unsupported PLY version (need 1.0)");
        if (text::next_tok(p, e, t)) return report.line(line, "unexpected " + t.q() + " on the format line");
        return true;
    }
    if (k.is("element")) {
        if (h.fmt == Fmt::None) return report.line(line, "element before the 'format' line");
        Elem el;
        el.line = line;
        Tok nm, c;
        long long cnt;
        if (!text::next_tok(p, e, nm) || !text::next_tok(p, e, c))
            return report.line(line, "expected 'element <name> <count>'");
        if (!text::parse_int(c.b, c.e, cnt) || cnt < 0) return report.line(line, "bad element count " + c.q());
        if (text::next_tok(p, e, t)) return report.line(line, "unexpected " + t.q() + " after the element count");
        el.name = nm.str();
        el.count = static_cast<uint64_t>(cnt);
        for (const Elem& o : h.elems)
            if (o.name == el.name) return report.line(line, "duplicate element " + nm.q());
        h.elems.push_back(el);
        return true;
    }
    if (k.is("property")) {
        if (h.elems.empty()) return report.line(line, "property before any element");
        Prop pr;
        pr.line = line;
        Tok ty, nm;
        if (!text::next_tok(p, e, ty)) return report.line(line, "expected 'property <type> <name>'");
        if (ty.is("list")) {
            Tok ct, it;
            if (!text::next_tok(p, e, ct) || !text::next_tok(p, e, it))
                return report.line(line, "expected 'property list <count type> <item type> <name>'");
            if (!parse_type(ct, pr.count)) return report.line(line, "unknown type " + ct.q());
            if (!parse_type(it, pr.type)) return report.line(line, "unknown type " + it.q());
            if (!info(pr.count).integer)
                return report.line(line, "list count type " + ct.q() + " is not an integer type");
            pr.list = true;
        } else if (!parse_type(ty, pr.type)) {
            return report.line(line, "unknown type " + ty.q());
        }
        if (!text::next_tok(p, e, nm)) return report.line(line, "property without a name");
        if (text::next_tok(p, e, t)) return report.line(line, "unexpected " + t.q() + " after the property name");
        pr.name = nm.str();
        Elem& el = h.elems.back();
        for (const Prop& o : el.props)
            if (o.name == pr.name) return report.line(line, "duplicate property " + nm.q());
        el.props.push_back(pr);
        return true;
    }
    return report.line(line, "unknown header keyword " + k.q());
}

// The vertex properties named `names` into `slots`; a list among them is an error.
bool find_scalars(const Elem& ve, const char* const (&names)[3], int (&slots)[3], const text::Report& report) {
    for (size_t j = 0; j < ve.props.size(); ++j)
        for (int a = 0; a < 3; ++a)
            if (ve.props[j].name == names[a]) {
                if (ve.props[j].list)
                    return report.line(ve.props[j].line, std::string("vertex property '") + names[a] + "' is a list");
                slots[a] = static_cast<int>(j);
            }
    return true;
}

// What the header says about the vertices, the faces and the room the counts need.
bool check_header(size_t n, const ReadOptions& options, const text::Report& report, Header& h) {
    for (size_t i = 0; i < h.elems.size(); ++i) {
        const Elem& el = h.elems[i];
        if (el.name == "vertex") h.vertex = static_cast<int>(i);
        if (el.name == "face") h.face = static_cast<int>(i);
    }
    if (h.vertex < 0) return report.line(h.lines, "no 'vertex' element (no vertices)");
    const Elem& ve = h.elems[h.vertex];
    if (!find_scalars(ve, kAxes, h.vx, report)) return false;
    for (int a = 0; a < 3; ++a)
        if (h.vx[a] < 0)
            return report.line(ve.line, std::string("element 'vertex' has no property '") + kAxes[a] + "'");
    if (ve.count == 0) return report.line(ve.line, "no vertices (element 'vertex' 0)");
    if (ve.count > std::numeric_limits<uint32_t>::max())
        return report.line(ve.line, "too many vertices (" + num(ve.count) + ")");
    if (h.face >= 0) {
        const Elem& fe = h.elems[h.face];
        for (size_t j = 0; j < fe.props.size(); ++j)
            if (fe.props[j].list && (fe.props[j].name == "vertex_indices" || fe.props[j].name == "vertex_index")) {
                h.findex = static_cast<int>(j);
                break;
            }
        if (h.findex < 0 && fe.count > 0)
            return report.line(fe.line, "element 'face' has no 'vertex_indices' list property");
        if (h.findex >= 0 && !info(fe.props[h.findex].type).integer)
            return report.line(fe.props[h.findex].line, "face index type '" +
                                                            std::string(info(fe.props[h.findex].type).name) +
                                                            "' is not an integer type");
    }
    // No declared count may exceed what the data could hold (binary: the fixed part of each
    // instance; ascii: at least one character and one separator per property).
    const uint64_t avail = n - h.data;
    uint64_t need = 0;
    for (const Elem& el : h.elems) {
        const uint64_t per = h.fmt == Fmt::Ascii ? 2 * static_cast<uint64_t>(el.props.size()) : el.min_bin();
        if (per == 0 || el.count == 0) continue;
        const uint64_t room = need <= avail + 1 ? (avail + 1 - need) : 0;
        if (el.count > room / per)
            return report.line(el.line, "element '" + el.name + "' declares " + num(el.count) +
                                            " items (each at least " + num(per) + " bytes), but only " + num(avail) +
                                            " bytes of data follow the header (file truncated or count wrong)");
        need += el.count * per;
    }
    if (options.vertex_colors) {
        int c[3] = {-1, -1, -1};
        if (!find_scalars(ve, kColours, c, report)) return false;
        if (c[0] >= 0 && c[1] >= 0 && c[2] >= 0) std::memcpy(h.colour, c, sizeof c);
    }
    return true;
}

bool parse_header(const char* d, size_t n, const ReadOptions& options, const text::Report& report, Header& h) {
    const size_t bom = text::bom_size(d, n);
    if (n == bom) return report.line(1, "empty file");
    text::Lines lines(d + bom, d + n, 0, text::Check::Text, &report);
    const char *b = nullptr, *e = nullptr;
    if (!lines.next(b, e)) return false;  // not text
    {
        const char* p = b;
        Tok t;
        if (!text::next_tok(p, e, t) || !t.is("ply") || text::next_tok(p, e, t))
            return report.line(1, "not a PLY file (the first line must be 'ply')");
    }
    bool ended = false;
    while (!ended && lines.next(b, e))
        if (!statement(b, e, lines.line(), report, h, ended)) return false;
    if (lines.bad()) {
        report.err += " in the PLY header (no 'end_header' before binary data?)";
        return false;
    }
    if (!ended) return report.line(lines.line(), "header has no 'end_header' (file truncated?)");
    if (h.fmt == Fmt::None) return report.line(lines.line(), "header has no 'format' line");
    h.data = static_cast<size_t>(lines.rest() - d);
    h.lines = lines.line();
    return check_header(n, options, report, h);
}

// ---------------------------------------------------------------------------------------------
// Vertex colours: each vertex's raw red, green and blue, read with the geometry and turned into
// bytes once the geometry is known good (so its errors come first, in file order).

struct Colours {
    std::vector<double> raw;  // 3 per vertex
    PT type[3] = {PT::U8, PT::U8, PT::U8};
};

// A colour value of type t to 0..255; false when it is out of the type's colour range.
bool colour_byte(double v, PT t, uint8_t& out) {
    if (!info(t).integer) {
        if (std::isnan(v)) return false;
        const double c = v < 0 ? 0 : v > 1 ? 1 : v;
        out = static_cast<uint8_t>(std::lround(c * 255.0));
        return true;
    }
    if (t == PT::U16) {
        out = static_cast<uint8_t>(std::lround(v / 257.0));  // 65535 / 255 = 257
        return true;
    }
    if (!(v >= 0 && v <= 255)) return false;
    out = static_cast<uint8_t>(v);
    return true;
}

bool finish_colours(const Colours& c, const text::Report& report, Mesh& m) {
    std::vector<uint8_t>& rgb = m.attributes.rgb;
    rgb.resize(c.raw.size());
    for (size_t i = 0; i < c.raw.size(); ++i) {
        const PT t = c.type[i % 3];
        if (colour_byte(c.raw[i], t, rgb[i])) continue;
        char shown[32];
        std::snprintf(shown, sizeof shown, "%.9g", c.raw[i]);
        return report.file("vertex " + num(i / 3) + ": colour '" + kColours[i % 3] + "' value " + shown +
                           (info(t).integer ? " out of range (0..255 expected)" : " is not a number (0..1 expected)"));
    }
    return true;
}

// ---------------------------------------------------------------------------------------------
// Binary data

bool parse_binary(const char* d, size_t n, const text::Report& report, const Header& h, Mesh& m, Colours& col) {
    const u8* data = reinterpret_cast<const u8*>(d);
    const bool big = h.fmt == Fmt::BE;
    const uint64_t nv = h.elems[h.vertex].count;
    size_t pos = h.data;
    auto truncated = [&](const Elem& el, uint64_t read) {
        return report.byte(pos, "file truncated in element '" + el.name + "' (declared " + num(el.count) +
                                    ", read " + num(read) + ")");
    };
    for (size_t ei = 0; ei < h.elems.size(); ++ei) {
        const Elem& el = h.elems[ei];
        if (el.count == 0 || el.props.empty()) continue;
        const bool is_vertex = static_cast<int>(ei) == h.vertex;
        const bool is_face = static_cast<int>(ei) == h.face;
        if (el.all_scalar()) {
            const size_t stride = el.min_bin();
            const uint64_t fit = (n - pos) / stride;
            if (!is_vertex) {
                if (fit < el.count) {
                    pos += static_cast<size_t>(fit) * stride;
                    return truncated(el, fit);
                }
                pos += static_cast<size_t>(el.count) * stride;
                continue;
            }
            // Offsets and types: the three axes, then the three colours when kept.
            size_t off[6];
            PT ty[6];
            const int slots = h.colours() ? 6 : 3;
            for (int a = 0; a < slots; ++a) {
                const int j = a < 3 ? h.vx[a] : h.colour[a - 3];
                size_t o = 0;
                for (int q = 0; q < j; ++q) o += info(el.props[q].type).size;
                off[a] = o;
                ty[a] = el.props[j].type;
            }
            const uint64_t cnt = fit < el.count ? fit : el.count;
            m.xyz.resize(static_cast<size_t>(cnt) * 3);
            if (h.colours()) col.raw.resize(static_cast<size_t>(cnt) * 3);
            double* out = m.xyz.data();
            for (uint64_t i = 0; i < cnt; ++i, pos += stride) {
                for (int a = 0; a < 3; ++a) {
                    const double v = load_real(data + pos + off[a], ty[a], big);
                    if (!std::isfinite(v))
                        return report.byte(pos + off[a], "non-finite coordinate in vertex " + num(i));
                    *out++ = v;
                }
                for (int a = 3; a < slots; ++a) col.raw[3 * i + (a - 3)] = load_real(data + pos + off[a], ty[a], big);
            }
            if (cnt < el.count) return truncated(el, cnt);
            continue;
        }
        // Elements with list properties: one instance at a time.
        const Elem* fe = is_face ? &el : nullptr;
        if (is_vertex) {
            mesh::reserve_bounded(m.xyz, el.count, n - pos, el.min_bin(), 3);
        } else if (fe) {
            const size_t minvalid = el.min_bin() + 3 * info(el.props[h.findex].type).size;
            mesh::reserve_bounded(m.tri, el.count, n - pos, minvalid, 3);
        }
        for (uint64_t i = 0; i < el.count; ++i) {
            double c[3] = {0, 0, 0}, rgb[3] = {0, 0, 0};
            for (size_t j = 0; j < el.props.size(); ++j) {
                const Prop& pr = el.props[j];
                if (!pr.list) {
                    const size_t sz = info(pr.type).size;
                    if (n - pos < sz) return truncated(el, i);
                    if (is_vertex) {
                        const int a = h.axis_of(j);
                        if (a >= 0) {
                            c[a] = load_real(data + pos, pr.type, big);
                            if (!std::isfinite(c[a]))
                                return report.byte(pos, "non-finite coordinate in vertex " + num(i));
                        }
                        const int k = h.colour_of(j);
                        if (k >= 0) rgb[k] = load_real(data + pos, pr.type, big);
                    }
                    pos += sz;
                    continue;
                }
                const size_t csz = info(pr.count).size, isz = info(pr.type).size;
                if (n - pos < csz) return truncated(el, i);
                const long long k = load_int(data + pos, pr.count, big);
                if (k < 0)
                    return report.byte(pos, "negative list count " + snum(k) + " in element '" + el.name + "'");
                const size_t count_at = pos;
                pos += csz;
                const uint64_t ku = static_cast<uint64_t>(k);
                if (ku > (n - pos) / isz) {
                    truncated(el, i);
                    report.err += ": list '" + pr.name + "' has " + num(ku) + " items of " + num(isz) + " bytes, " +
                                  num(n - pos) + " bytes left";
                    return false;
                }
                if (fe && static_cast<int>(j) == h.findex) {
                    if (ku < 3)
                        return report.byte(count_at,
                                           "face " + num(i) + " has " + num(ku) + " vertices (need at least 3)");
                    mesh::Fan fan(m.tri);
                    for (uint64_t q = 0; q < ku; ++q, pos += isz) {
                        const long long idx = load_int(data + pos, pr.type, big);
                        if (idx < 0 || static_cast<uint64_t>(idx) >= nv)
                            return report.byte(pos, "face index " + snum(idx) + " out of range (0.." + num(nv - 1) +
                                                        ")");
                        fan.add(static_cast<uint32_t>(idx));
                    }
                } else {
                    pos += static_cast<size_t>(ku * isz);
                }
            }
            if (is_vertex) {
                m.xyz.insert(m.xyz.end(), c, c + 3);
                if (h.colours()) col.raw.insert(col.raw.end(), rgb, rgb + 3);
            }
        }
    }
    // Trailing bytes: a stray newline is tolerated, anything else means the counts are wrong.
    for (size_t q = pos; q < n; ++q)
        if (!text::is_space(d[q]) && d[q] != '\n')
            return report.byte(pos, num(n - pos) + " bytes of unexpected data after the last element (counts wrong?)");
    return true;
}

// ---------------------------------------------------------------------------------------------
// ascii data

// One value of type ty from token t, for property pr at line `line`; is_coord: finiteness
// matters. iv (integer types) and dv receive it.
bool ascii_value(const Tok& t, const Prop& pr, PT ty, bool is_coord, size_t line, const text::Report& report,
                 long long& iv, double& dv) {
    const TypeInfo& ti = info(ty);
    if (ti.integer) {
        if (!text::parse_int(t.b, t.e, iv))
            return report.line(line, "expected an integer (" + std::string(ti.name) + ") for '" + pr.name +
                                         "', got " + t.q());
        if (iv < ti.lo || iv > ti.hi)
            return report.line(line, "value " + t.q() + " out of range for " + ti.name + " '" + pr.name + "'");
        dv = static_cast<double>(iv);
        return true;
    }
    const Num r = text::parse_real(t.b, t.e, dv);
    if (r == Num::Bad) return report.line(line, "expected a number for '" + pr.name + "', got " + t.q());
    if (r == Num::Overflow) dv = *t.b == '-' ? -HUGE_VAL : HUGE_VAL;
    if (is_coord) {
        if (r != Num::Ok) return report.line(line, mesh::coord_problem(r, t));
        if (ty == PT::F32) {
            dv = static_cast<double>(static_cast<float>(dv));
            if (!std::isfinite(dv)) return report.line(line, "coordinate " + t.q() + " out of range for float");
        }
    }
    return true;
}

// One element instance, the line [p, e).
bool ascii_instance(const char* p, const char* e, size_t line, const Header& h, size_t ei, const text::Report& report,
                    Mesh& m, Colours& col) {
    const Elem& el = h.elems[ei];
    const bool is_vertex = static_cast<int>(ei) == h.vertex;
    const bool is_face = static_cast<int>(ei) == h.face;
    const uint64_t nv = h.elems[h.vertex].count;
    Tok t;
    double c[3] = {0, 0, 0}, rgb[3] = {0, 0, 0};
    auto missing = [&](const Prop& pr) {
        return report.line(line, "too few values for element '" + el.name + "' (missing '" + pr.name + "')");
    };
    for (size_t j = 0; j < el.props.size(); ++j) {
        const Prop& pr = el.props[j];
        long long iv = 0;
        double dv = 0;
        if (!pr.list) {
            if (!text::next_tok(p, e, t)) return missing(pr);
            const int axis = is_vertex ? h.axis_of(j) : -1;
            if (!ascii_value(t, pr, pr.type, axis >= 0, line, report, iv, dv)) return false;
            if (axis >= 0) c[axis] = dv;
            const int k = is_vertex ? h.colour_of(j) : -1;
            if (k >= 0) rgb[k] = dv;
            continue;
        }
        if (!text::next_tok(p, e, t)) return missing(pr);
        long long k;
        if (!ascii_value(t, pr, pr.count, false, line, report, k, dv)) return false;
        if (k < 0) return report.line(line, "negative list count " + snum(k) + " for '" + pr.name + "'");
        const bool idxlist = is_face && static_cast<int>(j) == h.findex;
        if (idxlist && k < 3) return report.line(line, "face with " + snum(k) + " vertices (need at least 3)");
        mesh::Fan fan(m.tri);
        for (long long q = 0; q < k; ++q) {
            if (!text::next_tok(p, e, t))
                return report.line(line, "list '" + pr.name + "' declares " + snum(k) + " items but the line has " +
                                             snum(q));
            if (!ascii_value(t, pr, pr.type, false, line, report, iv, dv)) return false;
            if (!idxlist) continue;
            if (iv < 0 || static_cast<uint64_t>(iv) >= nv)
                return report.line(line, "face index " + snum(iv) + " out of range (0.." + num(nv - 1) + ")");
            fan.add(static_cast<uint32_t>(iv));
        }
    }
    if (text::next_tok(p, e, t))
        return report.line(line, "too many values for element '" + el.name + "' (unexpected " + t.q() + ")");
    if (is_vertex) {
        m.xyz.insert(m.xyz.end(), c, c + 3);
        if (h.colours()) col.raw.insert(col.raw.end(), rgb, rgb + 3);
    }
    return true;
}

bool parse_ascii(const char* d, size_t n, const text::Report& report, const Header& h, Mesh& m, Colours& col) {
    const char* end = d + n;
    text::Lines lines(d + h.data, end, h.lines, text::Check::Text, &report);
    const char *b = nullptr, *e = nullptr;
    for (size_t ei = 0; ei < h.elems.size(); ++ei) {
        const Elem& el = h.elems[ei];
        if (el.count == 0 || el.props.empty()) continue;
        const size_t rest = static_cast<size_t>(end - lines.rest());
        if (static_cast<int>(ei) == h.vertex) {
            mesh::reserve_bounded(m.xyz, el.count, rest, 2 * el.props.size(), 3);
            if (h.colours()) mesh::reserve_bounded(col.raw, el.count, rest, 2 * el.props.size(), 3);
        }
        if (static_cast<int>(ei) == h.face) mesh::reserve_bounded(m.tri, el.count, rest, 2 * el.props.size() + 6, 3);
        for (uint64_t i = 0; i < el.count; ++i) {
            // next_content strips '#': ascii PLY bodies have no comments, but a '#' cannot be part
            // of a number either, so the line is then reported as short.
            if (!lines.next_content(b, e))
                return lines.bad() ? false
                                   : report.line(lines.line() + 1, "file truncated in element '" + el.name +
                                                                       "' (declared " + num(el.count) + ", read " +
                                                                       num(i) + ")");
            if (!ascii_instance(b, e, lines.line(), h, ei, report, m, col)) return false;
        }
    }
    if (lines.next_content(b, e))
        return report.line(lines.line(), "extra data after the last element (counts wrong?)");
    return !lines.bad();
}

// ---------------------------------------------------------------------------------------------
// ReadOptions::keep_source: the header's lines and every value, gathered from a file the parser
// has accepted (so nothing here can fail but the memory).

const char* const kSlots[6] = {"x", "y", "z", "nx", "ny", "nz"};

void keep_source(const char* d, size_t n, const Header& h, Mesh& m) {
    MeshSource s;
    s.kind = MeshSource::Kind::Ply;
    s.encoding = h.fmt == Fmt::Ascii ? MeshSource::Encoding::Ascii
                 : h.fmt == Fmt::LE  ? MeshSource::Encoding::LE
                                     : MeshSource::Encoding::BE;
    bool extras = false;
    s.vertex = h.vertex;
    for (const Elem& el : h.elems) {
        MeshSource::Elem e;
        e.name = el.name;
        e.count = el.count;
        for (const Prop& pr : el.props) {
            MeshSource::Prop q;
            q.name = pr.name;
            q.list = pr.list;
            q.type = static_cast<uint8_t>(pr.type);
            q.count = static_cast<uint8_t>(pr.count);
            e.props.push_back(q);
        }
        s.elems.push_back(e);
    }
    // Extras: an element but vertex and face, a vertex property but x, y, z, a face property but
    // the index list.
    for (size_t i = 0; i < h.elems.size(); ++i) {
        const Elem& el = h.elems[i];
        if (static_cast<int>(i) == h.vertex) {
            if (el.props.size() != 3) extras = true;
        } else if (static_cast<int>(i) == h.face) {
            if (el.props.size() != 1) extras = true;
        } else {
            extras = true;
        }
    }
    const Elem& ve = h.elems[h.vertex];
    for (size_t j = 0; j < ve.props.size(); ++j)
        for (int k = 0; k < 6; ++k)
            if (!ve.props[j].list && ve.props[j].name == kSlots[k]) s.slot[k] = static_cast<int>(j);
    if (s.slot[3] < 0 || s.slot[4] < 0 || s.slot[5] < 0) s.slot[3] = s.slot[4] = s.slot[5] = -1;
    // The header's lines after "ply".
    {
        const char* p = d + text::bom_size(d, n);
        const char* end = d + h.data;
        bool first = true;
        int elem = -1;
        while (p < end) {
            const char* nl = static_cast<const char*>(std::memchr(p, '\n', static_cast<size_t>(end - p)));
            const char* e = nl ? nl : end;
            const char* le = e;
            while (le > p && text::is_space(le[-1])) --le;  // trailing white space (CRs) dropped
            const char* q = p;
            Tok k, t;
            p = nl ? nl + 1 : end;
            if (first) {
                first = false;
                continue;
            }
            if (text::next_tok(q, le, k) && k.is("end_header")) break;
            std::string line(k.b ? k.b : le, le);
            int role = -1;
            if (k.is("format")) role = -2;
            if (k.is("comment") || k.is("obj_info")) extras = true;
            if (k.is("element")) ++elem;
            if (k.is("property") && elem == h.vertex) {
                Tok last;
                while (text::next_tok(q, le, t)) last = t;
                for (int r = 0; r < 6; ++r)
                    if (last.b && last.is(kSlots[r]) && s.slot[r] >= 0) role = r;
            }
            s.header.push_back(line);
            s.header_role.push_back(role);
        }
    }
    if (!extras) return;
    // The values.
    const u8* data = reinterpret_cast<const u8*>(d);
    const bool big = h.fmt == Fmt::BE;
    if (h.fmt != Fmt::Ascii) {
        size_t pos = h.data;
        for (size_t ei = 0; ei < h.elems.size(); ++ei) {
            const Elem& el = h.elems[ei];
            std::vector<double>& out = s.elems[ei].values;
            for (uint64_t i = 0; i < el.count; ++i)
                for (const Prop& pr : el.props) {
                    if (!pr.list) {
                        out.push_back(load_real(data + pos, pr.type, big));
                        pos += info(pr.type).size;
                        continue;
                    }
                    const long long k = load_int(data + pos, pr.count, big);
                    pos += info(pr.count).size;
                    out.push_back(static_cast<double>(k));
                    for (long long q = 0; q < k; ++q, pos += info(pr.type).size)
                        out.push_back(load_real(data + pos, pr.type, big));
                }
        }
    } else {
        text::Lines lines(d + h.data, d + n);
        const char *b = nullptr, *e = nullptr;
        for (size_t ei = 0; ei < h.elems.size(); ++ei) {
            const Elem& el = h.elems[ei];
            if (el.count == 0 || el.props.empty()) continue;
            std::vector<double>& out = s.elems[ei].values;
            for (uint64_t i = 0; i < el.count && lines.next_content(b, e); ++i) {
                Tok t;
                double v = 0;
                while (text::next_tok(b, e, t)) {
                    if (text::parse_real(t.b, t.e, v) != Num::Ok) v = 0;  // checked by the parser
                    out.push_back(v);
                }
            }
        }
    }
    s.vertices = m.vertex_count();
    s.triangles = m.triangle_count();
    s.tri_hash = source::hash_triangles(m.tri);
    m.attributes.source = std::make_shared<const MeshSource>(std::move(s));
}

bool parse_impl(const char* d, size_t n, const std::string& name, const ReadOptions& options, Mesh& m,
                std::string& err) {
    const text::Report report{name, err};
    Header h;
    if (!parse_header(d, n, options, report, h)) return false;
    Colours col;
    if (h.colours())
        for (int k = 0; k < 3; ++k) col.type[k] = h.elems[h.vertex].props[h.colour[k]].type;
    const bool ok = h.fmt == Fmt::Ascii ? parse_ascii(d, n, report, h, m, col) : parse_binary(d, n, report, h, m, col);
    if (!ok || (h.colours() && !finish_colours(col, report, m))) return false;
    if (options.keep_source) keep_source(d, n, h, m);
    return true;
}

// "ply" alone on the first line.
bool sniff(const char* d, size_t n) {
    const char* b = d + text::bom_size(d, n);
    const char* end = d + n;
    return end - b >= 4 && std::memcmp(b, "ply", 3) == 0 && (b[3] == '\n' || b[3] == '\r');
}

// ---------------------------------------------------------------------------------------------
// Writer

bool report_float_range(const std::string& path, size_t vertex, std::string& err) {
    err = text::message(path, text::Where::file(),
                        "refusing to write: vertex " + num(vertex) +
                            " has a coordinate beyond the float range (write double coordinates)");
    return false;
}

inline void store_le(char* p, uint64_t v, int n) {
    for (int i = 0; i < n; ++i) {
        p[i] = static_cast<char>(static_cast<u8>(v & 0xFF));
        v >>= 8;
    }
}

bool write_impl(const std::string& path, const Mesh& m, bool ascii, bool single, std::string& err) {
    if (!mesh::check_writable(path, m, err)) return false;
    for (size_t i = 0; single && i < m.xyz.size(); ++i)
        if (std::fabs(m.xyz[i]) > static_cast<double>(std::numeric_limits<float>::max()))
            return report_float_range(path, i / 3, err);
    const std::vector<uint8_t>& rgb = m.attributes.rgb;
    const bool colours = !rgb.empty();
    OutputFile w;
    if (!w.open(path, err)) return false;
    w.put(std::string("ply\nformat ") + (ascii ? "ascii" : "binary_little_endian") + " 1.0\ncomment " +
          (colours ? "dffd: per-vertex colours" : "written by dffd") + "\nelement vertex " + num(m.vertex_count()) +
          (single ? "\nproperty float x\nproperty float y\nproperty float z\n"
                  : "\nproperty double x\nproperty double y\nproperty double z\n") +
          (colours ? "property uchar red\nproperty uchar green\nproperty uchar blue\n" : "") + "element face " +
          num(m.triangle_count()) + "\nproperty list uchar uint vertex_indices\nend_header\n");
    for (size_t i = 0; i < m.xyz.size(); i += 3) {
        w.need(3 * 32 + 3 * 4 + 4);
        char* p = w.cur();
        for (int k = 0; k < 3; ++k) {
            if (single) {
                const float f = static_cast<float>(m.xyz[i + k]);
                if (ascii) {
                    if (k) *p++ = ' ';
                    p = std::to_chars(p, p + 32, f).ptr;
                } else {
                    uint32_t u;
                    std::memcpy(&u, &f, 4);
                    store_le(p, u, 4);
                    p += 4;
                }
            } else if (ascii) {
                if (k) *p++ = ' ';
                p = mesh::put_double(p, m.xyz[i + k]);
            } else {
                uint64_t u;
                std::memcpy(&u, &m.xyz[i + k], 8);
                store_le(p, u, 8);
                p += 8;
            }
        }
        for (int k = 0; colours && k < 3; ++k) {
            if (ascii) {
                *p++ = ' ';
                p = mesh::put_uint(p, rgb[i + k]);
            } else {
                *p++ = static_cast<char>(rgb[i + k]);
            }
        }
        if (ascii) *p++ = '\n';
        w.advance(p);
    }
    for (size_t i = 0; i < m.tri.size(); i += 3) {
        w.need(3 * 24 + 4);
        char* p = w.cur();
        *p++ = ascii ? '3' : static_cast<char>(3);
        for (int k = 0; k < 3; ++k) {
            if (ascii) {
                *p++ = ' ';
                p = mesh::put_uint(p, m.tri[i + k]);
            } else {
                store_le(p, m.tri[i + k], 4);
                p += 4;
            }
        }
        if (ascii) *p++ = '\n';
        w.advance(p);
    }
    return w.commit(err);
}

bool write_default(const std::string& path, const Mesh& m, std::string& err) {
    return write_ply(path, m, WriteOptions(), err);
}

const char* const kExtensions[] = {"ply", nullptr};

}  // namespace

extern const MeshFormat kPlyFormat = {"PLY", kExtensions, true, true, sniff, parse_impl, write_default};

bool parse_ply(const char* data, size_t size, const std::string& name, Mesh& out, std::string& err) {
    return parse_mesh(kPlyFormat, data, size, name, ReadOptions(), out, err);
}

bool write_ply(const std::string& path, const Mesh& m, bool ascii, std::string& err) {
    WriteOptions o;
    o.ply_encoding = ascii ? WriteOptions::Encoding::Ascii : WriteOptions::Encoding::Binary;
    return write_ply(path, m, o, err);
}

bool write_ply(const std::string& path, const Mesh& m, const WriteOptions& o, std::string& err) {
    return mesh::guard_write(path, err, [&] {
        const MeshSource* src = m.attributes.source.get();
        if (src && src->kind == MeshSource::Kind::Ply) {
            if (!mesh::check_writable(path, m, err) || !source::matches(path, m, *src, err)) return false;
            return source::write_ply_source(path, m, *src, o, err);
        }
        return write_impl(path, m, o.ply_encoding == WriteOptions::Encoding::Ascii,
                          o.ply_precision == WriteOptions::Precision::Float, err);
    });
}

}  // namespace dffd_io

// dffd_io: Wavefront OBJ, reader and writer (dffd/io/mesh.h).
#include <cstring>
#include <limits>

#include "dffd/io/file.h"
#include "mesh_format.h"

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

// "a", "a/b", "a/b/c", "a//c": returns the vertex index in `a`; b and c must be integers or empty.
bool face_ref(const Tok& t, long long& a) {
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
        long long ignored;
        if (q > p && !text::parse_int(p, q, ignored)) return false;
        p = q;
    }
    return p == t.e;
}

bool vertex(const char* p, const char* e, size_t line, const text::Report& report, Mesh& m) {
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
    while (text::next_tok(p, e, t))  // optional w or vertex colour: must be numbers, ignored
        if (!text::is_number(t)) return report.line(line, "unexpected " + t.q() + " after vertex coordinates");
    if (m.xyz.size() / 3 >= std::numeric_limits<uint32_t>::max()) return report.line(line, "too many vertices");
    m.xyz.insert(m.xyz.end(), c, c + 3);
    return true;
}

bool face(const char* p, const char* e, size_t line, const text::Report& report, Mesh& m) {
    const long long nv = static_cast<long long>(m.xyz.size() / 3);
    mesh::Fan fan(m.tri);
    Tok t;
    long long a;
    bool plain;
    while (text::next_int(p, e, t, a, plain)) {
        if (!plain) {  // "a/b/c" and the like, or garbage
            while (p < e && !text::is_space(*p)) ++p;
            t.e = p;
            if (!face_ref(t, a)) return report.line(line, "bad face vertex " + t.q());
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
        fan.add(static_cast<uint32_t>(idx));
    }
    if (fan.corners() < 3)
        return report.line(line, "face with " + text::num(fan.corners()) + " vertices (need at least 3)");
    return true;
}

bool parse_impl(const char* d, size_t n, const std::string& name, const ReadOptions&, Mesh& m,
                std::string& err) {
    const text::Report report{name, err};
    const char* body;
    if (!mesh::text_body(d, n, report, body)) return false;
    text::Lines lines(body, d + n, 0, text::Check::Text, &report);
    const char *b = nullptr, *e = nullptr;
    while (lines.next(b, e)) {
        e = text::strip_comment(b, e);
        const char* p = b;
        Tok k;
        if (!text::next_tok(p, e, k)) continue;
        if (k.is("v")) {
            if (!vertex(p, e, lines.line(), report, m)) return false;
        } else if (k.is("f")) {
            if (!face(p, e, lines.line(), report, m)) return false;
        } else if (!ignored_keyword(k)) {
            return report.line(lines.line(), "unknown keyword " + k.q());
        }
    }
    return mesh::text_end(lines, report, m);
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

// dffd_io: Object File Format (OFF), reader (dffd/io/mesh.h).
#include <cstring>
#include <limits>

#include "mesh_format.h"

namespace dffd_io {

namespace {

using text::Tok;
using text::Num;
using text::num;
using text::snum;

// Accepted headers: [ST][C][N]OFF, i.e. OFF, COFF, NOFF, CNOFF, STOFF, STCOFF, STNOFF, STCNOFF.
// 4OFF / nOFF (homogeneous / n-dimensional) and "OFF BINARY" are rejected as unsupported.
enum class Header { Ok, Unsupported, Missing };

Header header(const Tok& t) {
    const char* p = t.b;
    const char* e = t.e;
    if (e - p < 3 || std::memcmp(e - 3, "OFF", 3) != 0) return Header::Missing;
    e -= 3;
    if (e - p >= 2 && p[0] == 'S' && p[1] == 'T') p += 2;
    if (p < e && *p == 'C') ++p;
    if (p < e && *p == 'N') ++p;
    return p == e ? Header::Ok : Header::Unsupported;
}

// "OFF BINARY" on the first line with content, recognised before the text check, which its
// data would fail: that line, or 0.
size_t binary_header_line(const char* d, size_t n) {
    text::Lines first(d + text::bom_size(d, n), d + n);
    const char *b = nullptr, *e = nullptr;
    Tok h, bin;
    if (first.next_content(b, e) && text::next_tok(b, e, h) && header(h) == Header::Ok && text::next_tok(b, e, bin) &&
        bin.is("BINARY"))
        return first.line();
    return 0;
}

bool vertex_line(const char* p, const char* e, size_t line, const text::Report& report, Mesh& m) {
    Tok t;
    double c[3];
    for (int k = 0; k < 3; ++k) {
        Num r;
        if (!text::next_real(p, e, t, c[k], r))
            return report.line(line, "expected 3 coordinates, got " + num(static_cast<uint64_t>(k)));
        if (r == Num::Bad) return report.line(line, "expected 3 coordinates, got " + t.q());
        if (r != Num::Ok) return report.line(line, mesh::coord_problem(r, t));
    }
    while (text::next_tok(p, e, t))  // normals / colours / texture coordinates: ignored
        if (!text::is_number(t)) return report.line(line, "unexpected " + t.q() + " after vertex coordinates");
    m.xyz.insert(m.xyz.end(), c, c + 3);
    return true;
}

bool face_line(const char* p, const char* e, size_t line, uint64_t nv, const text::Report& report, Mesh& m) {
    Tok t;
    long long k;
    text::next_tok(p, e, t);
    if (!text::parse_int(t.b, t.e, k)) return report.line(line, "expected a face vertex count, got " + t.q());
    if (k < 3) return report.line(line, "face with " + snum(k) + " vertices (need at least 3)");
    mesh::Fan fan(m.tri);
    for (long long j = 0; j < k; ++j) {
        long long idx;
        bool ok;
        if (!text::next_int(p, e, t, idx, ok))
            return report.line(line, "face declares " + snum(k) + " vertices but lists " + snum(j));
        if (!ok) return report.line(line, "bad face index " + t.q());
        if (idx < 0 || static_cast<uint64_t>(idx) >= nv)
            return report.line(line, "face index " + snum(idx) + " out of range (0.." + num(nv - 1) + ")");
        fan.add(static_cast<uint32_t>(idx));
    }
    while (text::next_tok(p, e, t))  // face colour: ignored
        if (!text::is_number(t)) return report.line(line, "unexpected " + t.q() + " after face indices");
    return true;
}

bool parse_impl(const char* d, size_t n, const std::string& name, const ReadOptions&, Mesh& m,
                std::string& err) {
    const text::Report report{name, err};
    const char* end = d + n;
    if (const size_t line = binary_header_line(d, n)) return report.line(line, "binary OFF is not supported");
    const char* body;
    if (!mesh::text_body(d, n, report, body)) return false;
    text::Lines lines(body, end, 0, text::Check::Text, &report);
    const char *b = nullptr, *e = nullptr;
    if (!lines.next_content(b, e))
        return lines.bad() ? false : report.line(lines.line(), "no vertices (only comments)");
    const char* p = b;
    Tok t;
    text::next_tok(p, e, t);
    const Header h = header(t);
    if (h == Header::Missing) return report.line(lines.line(), "missing OFF header, got " + t.q());
    if (h == Header::Unsupported) return report.line(lines.line(), "unsupported OFF variant " + t.q());
    // counts: on the header line or on the next content line
    {
        Tok c;
        if (!text::next_tok(p, e, c)) {
            if (!lines.next_content(b, e))
                return lines.bad() ? false
                                   : report.line(lines.line(), "file truncated: missing the counts line");
            p = b;
        } else {
            p = c.b;
        }
    }
    const size_t counts_line = lines.line();
    long long cnt[3] = {0, 0, 0};
    int ncnt = 0;
    while (text::next_tok(p, e, t)) {
        if (ncnt == 3 || !text::parse_int(t.b, t.e, cnt[ncnt]) || cnt[ncnt] < 0)
            return report.line(lines.line(), "expected 'vertices faces [edges]' counts, got " + t.q());
        ++ncnt;
    }
    if (ncnt < 2) return report.line(lines.line(), "expected 'vertices faces [edges]' counts");
    const uint64_t nv = static_cast<uint64_t>(cnt[0]);
    const uint64_t nf = static_cast<uint64_t>(cnt[1]);
    if (nv == 0) return report.line(counts_line, "no vertices (declared 0)");
    // A vertex line takes at least 6 bytes ("0 0 0\n"), a face line at least 2 (a well-formed one
    // 8, but a short one must get its own message): a count the rest of the file cannot hold is
    // rejected before anything is allocated.
    const uint64_t rest = static_cast<uint64_t>(end - lines.rest());
    if (nv > rest || nf > rest || nv * 6 + nf * 2 > rest + 1)
        return report.line(counts_line, "declared " + num(nv) + " vertices and " + num(nf) + " faces, but only " +
                                            num(rest) + " bytes follow (file truncated or counts wrong)");
    if (nv > std::numeric_limits<uint32_t>::max()) return report.line(counts_line, "too many vertices");
    m.xyz.reserve(static_cast<size_t>(nv) * 3);
    mesh::reserve_bounded(m.tri, nf, static_cast<size_t>(rest), 8, 3);
    for (uint64_t i = 0; i < nv; ++i) {
        if (!lines.next_content(b, e))
            return lines.bad() ? false
                               : report.line(lines.line() + 1, "file truncated: declared " + num(nv) +
                                                                   " vertices, read " + num(i));
        if (!vertex_line(b, e, lines.line(), report, m)) return false;
    }
    for (uint64_t i = 0; i < nf; ++i) {
        if (!lines.next_content(b, e))
            return lines.bad() ? false
                               : report.line(lines.line() + 1,
                                             "file truncated: declared " + num(nf) + " faces, read " + num(i));
        if (!face_line(b, e, lines.line(), nv, report, m)) return false;
    }
    if (lines.next_content(b, e))
        return report.line(lines.line(), "extra data after the declared " + num(nf) + " faces (counts wrong?)");
    return !lines.bad();
}

// An OFF header (of any variant) first.
bool sniff(const char* d, size_t n) {
    Tok t;
    return mesh::first_token(d, n, t) && header(t) != Header::Missing;
}

const char* const kExtensions[] = {"off", nullptr};

}  // namespace

extern const MeshFormat kOffFormat = {"OFF", kExtensions, true, false, sniff, parse_impl, nullptr};

bool parse_off(const char* data, size_t size, const std::string& name, Mesh& out, std::string& err) {
    return parse_mesh(kOffFormat, data, size, name, ReadOptions(), out, err);
}

}  // namespace dffd_io

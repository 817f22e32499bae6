// dffd_io: xyz point files, "x y z" per line (dffd/io/mesh.h).
#include "mesh_format.h"

namespace dffd_io {

namespace {

using text::Num;
using text::Tok;

bool parse_impl(const char* d, size_t n, const std::string& name, const ReadOptions& o, Mesh& m,
                std::string& err) {
    const text::Report report{name, err};
    const char* body;
    if (!mesh::text_body(d, n, report, body)) return false;
    const char* end = d + n;
    // Shortest point line "0 0 0\n" is 6 bytes: bound the reservation by that and by the lines.
    mesh::reserve_bounded(m.xyz, text::count_newlines(body, end) + 1, static_cast<size_t>(end - body), 6, 3);
    text::Lines lines(body, end, 0, text::Check::Text, &report);
    const char *b = nullptr, *e = nullptr;
    while (lines.next(b, e)) {
        e = text::strip_comment(b, e);
        const char* p = b;
        Tok t;
        double c[3];
        bool point = false;
        for (int k = 0; k < 3; ++k) {
            Num r;
            if (!text::next_real(p, e, t, c[k], r)) {
                if (k == 0) break;
                return report.line(lines.line(), "expected 3 numbers, got " + text::num(static_cast<uint64_t>(k)));
            }
            if (r == Num::Bad) return report.line(lines.line(), "expected 3 numbers, got " + t.q());
            if (r != Num::Ok) return report.line(lines.line(), mesh::coord_problem(r, t));
            if (k == 2) {
                m.xyz.insert(m.xyz.end(), c, c + 3);
                point = true;
            }
        }
        // Columns after the third (normals, colours, weights, ...): ignored, but numbers; kept
        // (finite, as many on every line) when the options ask for them.
        size_t extra = 0;
        while (text::next_tok(p, e, t)) {
            if (!text::is_number(t))
                return report.line(lines.line(), "unexpected " + t.q() + " after the 3 coordinates");
            if (!o.point_columns) continue;
            double v = 0;
            const Num r = text::parse_real(t.b, t.e, v);
            if (r != Num::Ok) return report.line(lines.line(), mesh::coord_problem(r, t));
            m.attributes.extra.push_back(v);
            ++extra;
        }
        if (o.point_columns && point) {
            if (m.xyz.size() == 3) m.attributes.columns = extra;
            else if (extra != m.attributes.columns)
                return report.line(lines.line(), text::num(extra) + " columns after the coordinates, the first line " +
                                                     "has " + text::num(m.attributes.columns));
        }
    }
    return mesh::text_end(lines, report, m);
}

// A number first.
bool sniff(const char* d, size_t n) {
    Tok t;
    return mesh::first_token(d, n, t) && text::is_number(t);
}

const char* const kExtensions[] = {"xyz", "txt", "pts", nullptr};

}  // namespace

extern const MeshFormat kXyzFormat = {"xyz", kExtensions, false, false, sniff, parse_impl, nullptr};

bool parse_xyz(const char* data, size_t size, const std::string& name, Mesh& out, std::string& err) {
    return parse_mesh(kXyzFormat, data, size, name, ReadOptions(), out, err);
}

}  // namespace dffd_io

// libFuzzer target: the OBJ reader (dffd_io::parse_obj). Each input is parsed as it is (the
// invariants of fuzz_mesh.h; a mesh it accepts must survive write_obj and a second read bit for
// bit), and drives a generator of a valid OBJ file (dffd/io/mesh.h: "v x y z [w | r g b]", faces
// with a, a/b, a/b/c, a//c and negative indices fan-triangulated, the ignored statements, '#'
// comments, a BOM, CRLF), which must parse to exactly the generated mesh.
#include "fuzz_mesh.h"

namespace {

bool parse(const char* d, size_t n, const std::string& name, const dffd_io::ReadOptions&, dffd_io::Mesh& m,
           std::string& err) {
    return dffd_io::parse_obj(d, n, name, m, err);
}

// Statements the reader skips, with what may follow them.
const char* const kIgnored[] = {"vt 0.5 0.25",  "vn 0 0 1",    "vp 0.1 0.2", "g head left_ear", "o model",
                                "s 1",          "s off",       "usemtl skin", "mtllib head.mtl", "l 1 2",
                                "p 1",          "cstype bspline", "deg 3",     "end",             "vt 1e5 -2",
                                "g \xc3\xa9t\xc3\xa9"};

// One face corner for the 0-based vertex idx of nv defined so far.
std::string corner(fuzz::Choices& c, uint32_t idx, uint32_t nv) {
    const long long a = c.one_in(4) ? static_cast<long long>(idx) - nv : static_cast<long long>(idx) + 1;
    std::string s = fuzz::int_token(c, a);
    switch (c.below(5)) {
        case 1: s += "/" + std::to_string(c.range(1, 9)); break;
        case 2: s += "/" + std::to_string(c.range(1, 9)) + "/" + std::to_string(c.range(-9, 9)); break;
        case 3: s += "//" + std::to_string(c.range(1, 99)); break;
        default: break;
    }
    return s;
}

fuzz::Generated generate(fuzz::Choices& c) {
    fuzz::Generated g;
    fuzz::TextWriter w(fuzz::text_style(c, true));
    const uint32_t statements = 1 + c.below(40);
    uint32_t nv = 0;
    for (uint32_t s = 0; s < statements; ++s) {
        w.filler(c);
        const uint32_t kind = nv == 0 ? 0 : c.below(6);
        std::string line = fuzz::lead(c);
        if (kind <= 2) {  // a vertex
            line += "v";
            for (int k = 0; k < 3; ++k) {
                const fuzz::Real r = fuzz::real(c);
                line += fuzz::sep(c) + r.tok;
                g.mesh.xyz.push_back(r.value);
            }
            const uint32_t extra = c.below(5) == 4 ? (c.one_in(2) ? 1 : 3) : 0;  // w, or a colour
            for (uint32_t k = 0; k < extra; ++k) line += fuzz::sep(c) + fuzz::real(c).tok;
            ++nv;
        } else if (kind <= 4) {  // a face of 3 to 6 corners
            line += "f";
            std::vector<uint32_t> corners;
            for (uint32_t k = 3 + (c.one_in(3) ? c.below(4) : 0); k-- > 0;) {
                const uint32_t idx = c.below(nv);
                line += fuzz::sep(c) + corner(c, idx, nv);
                corners.push_back(idx);
            }
            fuzz::fan(corners, g.mesh.tri);
        } else {
            line += kIgnored[c.below(sizeof kIgnored / sizeof kIgnored[0])];
        }
        w.line(line + w.tail(c));
    }
    w.filler(c);
    g.file = w.finish();
    return g;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const dffd_io::ReadOptions none;
    dffd_io::Mesh m;
    std::string err;
    const bool ok = fuzz::parse_checked(parse, reinterpret_cast<const char*>(data), size, "fuzz", none, m, err);
    if (ok) fuzz::check_written(m, "/rt.obj", dffd_io::write_obj, parse, none);
    fuzz::check_kept_source(parse, reinterpret_cast<const char*>(data), size, ok, m, ".obj", dffd_io::write_obj);
    fuzz::Choices c(data, size);
    fuzz::check_generated(parse, generate(c), none);
    return 0;
}

// libFuzzer target: the XYZ reader (dffd_io::parse_xyz). Each input is parsed as it is (the
// invariants of fuzz_mesh.h), and drives a generator of a valid xyz file (dffd/io/mesh.h: "x y
// z" per line, further numeric columns ignored, '#' comments, blank lines, a BOM, CRLF), which
// must parse to exactly the generated points.
#include "fuzz_mesh.h"

namespace {

bool parse(const char* d, size_t n, const std::string& name, const dffd_io::ReadOptions&, dffd_io::Mesh& m,
           std::string& err) {
    return dffd_io::parse_xyz(d, n, name, m, err);
}

fuzz::Generated generate(fuzz::Choices& c) {
    fuzz::Generated g;
    fuzz::TextWriter w(fuzz::text_style(c, true));
    const uint32_t n = 1 + c.below(24);
    for (uint32_t i = 0; i < n; ++i) {
        w.filler(c);
        std::string line = fuzz::lead(c);
        for (int k = 0; k < 3; ++k) {
            const fuzz::Real r = fuzz::real(c);
            line += (k ? fuzz::sep(c) : "") + r.tok;
            g.mesh.xyz.push_back(r.value);
        }
        if (c.one_in(4))  // normals, colours, ...: numbers, ignored
            for (uint32_t k = 1 + c.below(4); k-- > 0;) line += fuzz::sep(c) + fuzz::real(c).tok;
        if (c.one_in(8)) line += fuzz::sep(c);  // white space at the end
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
    fuzz::parse_checked(parse, reinterpret_cast<const char*>(data), size, "fuzz", none, m, err);
    fuzz::Choices c(data, size);
    fuzz::check_generated(parse, generate(c), none);
    return 0;
}

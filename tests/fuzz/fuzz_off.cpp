// libFuzzer target: the OFF reader (dffd_io::parse_off). Each input is parsed as it is (the
// invariants of fuzz_mesh.h), and drives a generator of a valid OFF file (dffd/io/mesh.h: the
// [ST][C][N]OFF headers, the counts on the header line or the next, vertex lines with extra
// values, faces "n i0 .. i(n-1) [colour]" fan-triangulated, '#' comments and blank lines
// anywhere, a BOM, CRLF), which must parse to exactly the generated mesh.
#include "fuzz_mesh.h"

namespace {

bool parse(const char* d, size_t n, const std::string& name, const dffd_io::ReadOptions&, dffd_io::Mesh& m,
           std::string& err) {
    return dffd_io::parse_off(d, n, name, m, err);
}

fuzz::Generated generate(fuzz::Choices& c) {
    static const char* const kHeaders[] = {"OFF", "COFF", "NOFF", "CNOFF", "STOFF", "STCOFF", "STNOFF", "STCNOFF"};
    fuzz::Generated g;
    fuzz::TextWriter w(fuzz::text_style(c, true));
    const uint32_t nv = 1 + c.below(20), nf = c.below(16);
    std::string counts = fuzz::int_token(c, nv) + fuzz::sep(c) + fuzz::int_token(c, nf);
    if (c.below(3) != 2) counts += fuzz::sep(c) + fuzz::int_token(c, c.range(0, 50));  // edges: any count
    w.filler(c);
    const std::string header = fuzz::lead(c) + kHeaders[c.below(8)];
    if (c.one_in(2)) {
        w.line(header + fuzz::sep(c) + counts + w.tail(c));
    } else {
        w.line(header + w.tail(c));
        w.filler(c);
        w.line(fuzz::lead(c) + counts + w.tail(c));
    }
    for (uint32_t i = 0; i < nv; ++i) {
        w.filler(c);
        std::string line = fuzz::lead(c);
        for (int k = 0; k < 3; ++k) {
            const fuzz::Real r = fuzz::real(c);
            line += (k ? fuzz::sep(c) : "") + r.tok;
            g.mesh.xyz.push_back(r.value);
        }
        static const uint32_t kExtra[] = {0, 0, 0, 3, 4, 2, 6, 1};  // normal, colour, texture coordinates, ...
        for (uint32_t k = kExtra[c.below(8)]; k-- > 0;) line += fuzz::sep(c) + fuzz::real(c).tok;
        w.line(line + w.tail(c));
    }
    for (uint32_t f = 0; f < nf; ++f) {
        w.filler(c);
        const uint32_t k = 3 + (c.one_in(3) ? c.below(5) : 0);
        std::string line = fuzz::lead(c) + fuzz::int_token(c, k);
        std::vector<uint32_t> corners;
        for (uint32_t j = 0; j < k; ++j) {
            corners.push_back(c.below(nv));
            line += fuzz::sep(c) + fuzz::int_token(c, corners.back());
        }
        static const uint32_t kColour[] = {0, 0, 0, 3, 4, 1};  // a face colour: ignored
        for (uint32_t j = kColour[c.below(6)]; j-- > 0;) line += fuzz::sep(c) + fuzz::real(c).tok;
        fuzz::fan(corners, g.mesh.tri);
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

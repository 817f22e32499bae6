// libFuzzer target: the image list of `dffd texture --images` (dffd/io/image_list.h), parsed
// in memory and read from a file.
//
// The reference below decides every input from the documentation alone: a UTF-8 BOM skipped;
// lines end at LF; a control byte (below 0x20 other than tab, LF, VT, FF, CR; or DEL) anywhere
// in a line is an error at that line; each line trimmed of white space (space, tab, CR, VT, FF);
// blank lines and lines starting with '#' skipped; every other line one path, as it is; no path
// at all is an error ("no images listed"). The parser must agree both ways: the same paths and
// lines, or a failure with the message at the line of the first bad byte (or the whole-file
// message), and nothing left in its output. Then read_image_list on the same bytes in a file of
// the scratch directory must give the same paths, the relative ones prefixed with the list's
// directory.
#include <cstdio>
#include <string>
#include <vector>

#include "dffd/io/file.h"
#include "dffd/io/image_list.h"
#include "fuzz_check.h"
#include "fuzz_mesh.h"  // scratch_dir

namespace {

struct Reference {
    bool ok = false;
    size_t bad_line = 0;  // the line of the first control byte, or 0 (then: no images listed)
    std::vector<dffd_io::ListedImage> images;
};

bool control(unsigned char c) {
    return (c < 0x20 && c != '\t' && c != '\n' && c != '\v' && c != '\f' && c != '\r') || c == 0x7f;
}
bool white(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

Reference reference(const char* d, size_t n) {
    Reference r;
    size_t i = n >= 3 && static_cast<unsigned char>(d[0]) == 0xEF && static_cast<unsigned char>(d[1]) == 0xBB &&
                       static_cast<unsigned char>(d[2]) == 0xBF
                   ? 3
                   : 0;
    size_t line = 0;
    while (i < n) {
        ++line;
        size_t e = i;
        while (e < n && d[e] != '\n') ++e;
        for (size_t k = i; k < e; ++k)
            if (control(static_cast<unsigned char>(d[k]))) {
                r.bad_line = line;
                r.images.clear();
                return r;
            }
        size_t b = i, z = e;
        while (b < z && white(d[b])) ++b;
        while (z > b && white(d[z - 1])) --z;
        if (b < z && d[b] != '#') r.images.push_back({std::string(d + b, d + z), line});
        i = e + 1;
    }
    r.ok = !r.images.empty();
    return r;
}

void check_same(const std::vector<dffd_io::ListedImage>& got, const std::vector<dffd_io::ListedImage>& want,
                const std::string& dir) {
    FUZZ_CHECK(got.size() == want.size());
    for (size_t k = 0; k < got.size(); ++k) {
        const std::string& p = want[k].path;
        FUZZ_CHECK(got[k].line == want[k].line);
        FUZZ_CHECK(got[k].path == (p[0] == '/' ? p : dir + p));
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const char* d = reinterpret_cast<const char*>(data);
    const std::string name = "fuzz";
    const Reference want = reference(d, size);
    std::vector<dffd_io::ListedImage> got{{"stale", 9}};
    std::string err = "stale";
    const bool ok = dffd_io::parse_image_list(d, size, name, got, err);
    if (ok != want.ok) std::fprintf(stderr, "fuzz: the parser says %s, the reference %s\n", ok ? "ok" : err.c_str(),
                                    want.ok ? "ok" : "no");
    FUZZ_CHECK(ok == want.ok);
    if (ok) {
        check_same(got, want.images, "");
    } else {
        FUZZ_CHECK(got.empty());
        if (want.bad_line) {
            const std::string at = name + ":" + std::to_string(want.bad_line) + ": ";
            FUZZ_CHECK(err.compare(0, at.size(), at) == 0);
        } else {
            FUZZ_CHECK(err == name + ": no images listed");
        }
    }
    // The same bytes as a file: the relative paths from the list's directory.
    const std::string path = fuzz::scratch_dir() + "/list.txt";
    std::string werr;
    FUZZ_CHECK(dffd_io::write_file(path, data, size, werr));
    std::vector<dffd_io::ListedImage> read;
    const bool rok = dffd_io::read_image_list(path, read, werr);
    FUZZ_CHECK(rok == ok);
    if (rok) check_same(read, want.images, fuzz::scratch_dir() + "/");
    else FUZZ_CHECK(werr.compare(0, path.size(), path) == 0 && read.empty());
    return 0;
}

// libFuzzer target: the alignment inputs of dffd/io/landmarks.h and pp.h on arbitrary bytes.
// Every input goes through all four parsers (3D landmarks, 2D observations, cameras, MeshLab .pp): each
// refuses the others' formats within a few bytes, so this costs little and lets one corpus
// entry reach any of them. The range and duplicate checks run on whatever parsed.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "fuzz_check.h"
#include "dffd/io/landmarks.h"
#include "dffd/io/pp.h"

namespace {

const std::string kName = "fuzz";

// A message names the file.
void check_message(const std::string& err) {
    FUZZ_CHECK(err.size() > kName.size() && err.compare(0, kName.size(), kName) == 0);
}

// Line numbers are 1-based and within the file.
size_t line_count(const char* d, size_t n) {
    size_t lines = 1;
    for (size_t i = 0; i < n; ++i) lines += d[i] == '\n';
    return lines;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const char* d = reinterpret_cast<const char*>(data);
    const size_t lines = line_count(d, size);
    std::string err;

    std::vector<dffd_io::Landmark3d> l;
    if (dffd_io::parse_landmarks3d(d, size, kName, l, err)) {
        for (const dffd_io::Landmark3d& x : l) {
            FUZZ_CHECK(x.line >= 1 && x.line <= lines);
            for (double v : x.xyz) FUZZ_CHECK(std::isfinite(v));
        }
        std::string why;
        if (!dffd_io::check_landmarks3d(kName, l, 1000, why)) check_message(why);
    } else {
        check_message(err);
        FUZZ_CHECK(l.empty());
    }

    std::vector<dffd_io::Observation2d> o;
    err.clear();
    if (dffd_io::parse_observations2d(d, size, kName, o, err)) {
        for (const dffd_io::Observation2d& x : o) {
            FUZZ_CHECK(x.line >= 1 && x.line <= lines);
            FUZZ_CHECK(std::isfinite(x.u) && std::isfinite(x.v));
        }
        std::string why;
        if (!dffd_io::check_observations2d(kName, o, 1000, 4, why)) check_message(why);
    } else {
        check_message(err);
        FUZZ_CHECK(o.empty());
    }

    std::vector<double> cams;
    err.clear();
    if (dffd_io::parse_cameras(d, size, kName, cams, err)) {
        // At least one camera, 12 finite numbers each, and a left 3x3 that is not singular
        // (recomputed here in long double: the parser's test must not let a zero through).
        FUZZ_CHECK(!cams.empty() && cams.size() % 12 == 0);
        for (double v : cams) FUZZ_CHECK(std::isfinite(v));
        for (size_t c = 0; c < cams.size(); c += 12) {
            const double* P = cams.data() + c;
            const long double det =
                (long double)P[0] * ((long double)P[5] * P[10] - (long double)P[6] * P[9]) -
                (long double)P[1] * ((long double)P[4] * P[10] - (long double)P[6] * P[8]) +
                (long double)P[2] * ((long double)P[4] * P[9] - (long double)P[5] * P[8]);
            FUZZ_CHECK(det != 0);
        }
    } else {
        check_message(err);
        FUZZ_CHECK(cams.empty());
    }

    std::vector<dffd_io::PickedPoint> pp;
    err.clear();
    if (dffd_io::parse_pp(d, size, kName, pp, err)) {
        for (const dffd_io::PickedPoint& x : pp) {
            FUZZ_CHECK(x.line >= 1 && x.line <= lines);
            for (double v : x.xyz) FUZZ_CHECK(std::isfinite(v));
        }
    } else {
        check_message(err);
        FUZZ_CHECK(pp.empty());
    }
    return 0;
}

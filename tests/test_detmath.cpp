// The deterministic elementary functions (include/dffd/detmath.h): the same bits on every
// machine (a fingerprint of their values, recorded once and checked wherever the suite runs,
// under qemu too: tools/run.sh cross), their accuracy against long double where long double is
// wider than double, and the special values.
#include <doctest/doctest.h>

#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>

#include "dffd/detmath.h"
#include "test_util.h"

namespace {

using Fn = double (*)(double);
using RefFn = long double (*)(long double);

enum class Spread { linear, log_scale };

struct Case {
    const char* name;
    Fn f;
    RefFn ref;
    double lo, hi;  // linear: the interval; log_scale: the binary exponents, either sign
    Spread spread;
    double max_ulp;  // against long double
};

long double ref_exp(long double x) { return std::exp(x); }
long double ref_log(long double x) { return std::log(x); }
long double ref_sin(long double x) { return std::sin(x); }
long double ref_cos(long double x) { return std::cos(x); }
long double ref_cbrt(long double x) { return std::cbrt(x); }
long double ref_atan(long double x) { return std::atan(x); }
long double ref_asin(long double x) { return std::asin(x); }

// The bounds are what 2 x 10^6 arguments a range showed on x86-64, with a margin.
const Case kCases[] = {
    {"exp", dffd_exp, ref_exp, -745, 709.7, Spread::linear, 1.0},
    {"exp near 0", dffd_exp, ref_exp, -1, 1, Spread::linear, 1.0},
    {"log", dffd_log, ref_log, -1074, 1023, Spread::log_scale, 1.1},
    {"log near 1", dffd_log, ref_log, 0.9, 1.1, Spread::linear, 1.0},
    {"sin", dffd_sin, ref_sin, -10, 10, Spread::linear, 1.6},
    {"cos", dffd_cos, ref_cos, -10, 10, Spread::linear, 1.6},
    {"sin to 1.5e6", dffd_sin, ref_sin, -1.5e6, 1.5e6, Spread::linear, 2.5},
    {"cos to 1.5e6", dffd_cos, ref_cos, -1.5e6, 1.5e6, Spread::linear, 2.5},
    {"cbrt", dffd_cbrt, ref_cbrt, -1074, 1023, Spread::log_scale, 1.0},
    {"cbrt near 1", dffd_cbrt, ref_cbrt, -10, 10, Spread::linear, 1.0},
    {"atan", dffd_atan, ref_atan, -20, 20, Spread::linear, 1.8},
    {"atan, all scales", dffd_atan, ref_atan, -60, 60, Spread::log_scale, 1.8},
    {"asin", dffd_asin, ref_asin, -1, 1, Spread::linear, 3.5},
};

double argument(const Case& c, test_util::Rng& rng) {
    const double u = rng.uniform();
    if (c.spread == Spread::linear) return c.lo + (c.hi - c.lo) * u;
    const int e = (int)std::floor(c.lo + (c.hi - c.lo) * u);
    const double m = 1.0 + rng.uniform();
    const bool negative = c.f != dffd_log && (rng.next() & 1);
    return std::ldexp(negative ? -m : m, e);
}

uint64_t bits(double x) {
    uint64_t b;
    std::memcpy(&b, &x, sizeof b);
    return b;
}

// |got - ref| in units of the last place of the double nearest ref.
double ulps(double got, long double ref) {
    const double r = (double)ref;
    if (got == r) return 0;
    int e = 0;
    std::frexp(r == 0 ? DBL_MIN : r, &e);
    const double unit = std::ldexp(1.0, e - 53 < -1074 ? -1074 : e - 53);
    return (double)(std::fabs((long double)got - ref) / unit);
}

}  // namespace

TEST_CASE("detmath: the same bits on every machine") {
    // FNV-1a of the bit patterns of 20000 values of each case (arguments from the splitmix
    // generator, integer arithmetic: the same everywhere). Recorded on x86-64 (glibc 2.36, GCC
    // 12); AArch64 and 32-bit ARM (tools/run.sh cross) must give the same. Changing a function
    // changes its fingerprint: record the new one, and say why in the commit.
    const uint64_t expected[] = {
        0xb1af4f66fc83ea59ull, 0x6704d9cee0d06350ull, 0x911ae560d19c9345ull, 0x0bd86b0e2cf91df3ull,
        0xb90455cc19f911b3ull, 0x278056959df0ab5eull, 0xa6ed22c26c3d8066ull, 0x4085579ccdc835f3ull,
        0x2c5707ff2f67988cull, 0xea013ab9aa41bf0full, 0xdee5bc094fb14b74ull, 0x013437b6d331f306ull,
        0x2e13412f5d6317d9ull,
    };
    static_assert(sizeof expected / sizeof expected[0] == sizeof kCases / sizeof kCases[0],
                  "one fingerprint per case");
    for (size_t i = 0; i < sizeof kCases / sizeof kCases[0]; ++i) {
        const Case& c = kCases[i];
        CAPTURE(c.name);
        test_util::Rng rng(1000 + i);
        uint64_t h = 1469598103934665603ull;
        for (int k = 0; k < 20000; ++k) h = (h ^ bits(c.f(argument(c, rng)))) * 1099511628211ull;
        if (h != expected[i])
            std::printf("detmath fingerprint %zu (%s): 0x%016llxull\n", i, c.name, (unsigned long long)h);
        CHECK(h == expected[i]);
    }
}

TEST_CASE("detmath: accuracy against long double") {
    if (LDBL_MANT_DIG <= DBL_MANT_DIG) {
        // 32-bit ARM: long double is double, and the C library is no reference. The fingerprint
        // above says these are the values measured elsewhere.
        MESSAGE("long double has " << LDBL_MANT_DIG << " bits: accuracy not measured here");
        return;
    }
    for (const Case& c : kCases) {
        CAPTURE(c.name);
        test_util::Rng rng(7);
        double worst = 0, worst_x = 0;
        for (int k = 0; k < 100000; ++k) {
            const double x = argument(c, rng);
            const double e = ulps(c.f(x), c.ref((long double)x));
            if (e > worst) {
                worst = e;
                worst_x = x;
            }
        }
        CAPTURE(worst_x);
        CHECK(worst <= c.max_ulp);
    }
}

TEST_CASE("detmath: special values") {
    const double inf = INFINITY, nan = NAN;
    CHECK(dffd_exp(0.0) == 1.0);
    CHECK(dffd_exp(-0.0) == 1.0);
    CHECK(dffd_exp(inf) == inf);
    CHECK(dffd_exp(-inf) == 0.0);
    CHECK(dffd_exp(710.0) == inf);
    CHECK(std::isfinite(dffd_exp(709.78)));
    CHECK(dffd_exp(-746.0) == 0.0);
    CHECK(dffd_exp(-740.0) > 0.0);  // subnormal
    CHECK(dffd_log(1.0) == 0.0);
    CHECK(dffd_log(0.0) == -inf);
    CHECK(dffd_log(inf) == inf);
    CHECK(std::isnan(dffd_log(-1.0)));
    CHECK(dffd_log(0x1p-1074) == doctest::Approx(-744.4400719213812));
    CHECK(dffd_log(DBL_MAX) == doctest::Approx(709.782712893384));
    CHECK(dffd_log(2.0) == 0x1.62e42fefa39efp-1);  // the double nearest ln 2
    CHECK(dffd_sin(0.0) == 0.0);
    CHECK(std::signbit(dffd_sin(-0.0)));
    CHECK(dffd_cos(0.0) == 1.0);
    CHECK(dffd_sin(1e-300) == 1e-300);
    CHECK(std::isnan(dffd_sin(inf)));
    CHECK(std::isnan(dffd_cos(-inf)));
    CHECK(std::fabs(dffd_sin(1e12)) <= 1.0);  // beyond the accurate range: still a sine's size
    CHECK(dffd_cbrt(8.0) == 2.0);
    CHECK(dffd_cbrt(-27.0) == -3.0);
    CHECK(dffd_cbrt(0x1p-1074) == doctest::Approx(std::cbrt(0x1p-1074)));
    CHECK(std::signbit(dffd_cbrt(-0.0)));
    CHECK(dffd_cbrt(-inf) == -inf);
    CHECK(dffd_atan(1.0) == 0x1.921fb54442d18p-1);  // pi / 4
    CHECK(dffd_atan(inf) == 0x1.921fb54442d18p+0);  // pi / 2
    CHECK(dffd_atan(-inf) == -0x1.921fb54442d18p+0);
    CHECK(dffd_asin(1.0) == 0x1.921fb54442d18p+0);
    CHECK(dffd_asin(-1.0) == -0x1.921fb54442d18p+0);
    CHECK(std::isnan(dffd_asin(1.0000000000000002)));
    CHECK(dffd_asin(0.5) == doctest::Approx(0x1.0c152382d7366p-1));  // pi / 6
    for (Fn f : {dffd_exp, dffd_log, dffd_sin, dffd_cos, dffd_cbrt, dffd_atan, dffd_asin})
        CHECK(std::isnan(f(nan)));
}

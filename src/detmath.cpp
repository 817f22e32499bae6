// dffd: elementary functions with the same bits on every machine (see include/dffd/detmath.h).
//
// Each is a fixed sequence of double operations, without FMA contraction (DFFD_FP_FLAGS), and
// with no table or branch that depends on the processor. The methods are the textbook ones:
// additive argument reduction with the constant split so that the product of the reduction
// integer and its leading part is exact (Cody & Waite, "Software Manual for the Elementary
// Functions", 1980), then a truncated Taylor series evaluated by Horner's rule, its first
// neglected term below 2^-60 relative over the reduced interval. The series' coefficients are
// 1/n! and 1/(2k+1) rounded to double, written out in hexadecimal so that no compiler's
// constant folding is involved.
#include "dffd/detmath.h"

#include <cmath>
#include <limits>

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// ln 2 = kLn2Hi + kLn2Lo; kLn2Hi has 42 significant bits, so k kLn2Hi is exact for |k| < 2^11.
constexpr double kLn2Hi = 0x1.62e42fefa3800p-1;
constexpr double kLn2Lo = 0x1.ef35793c76730p-45;
constexpr double kInvLn2 = 0x1.71547652b82fep+0;
// pi / 2 = kPio2_1 + kPio2_2 + kPio2_3; the first two have 33 significant bits, so their
// products with the quadrant number k are exact for |k| < 2^20.
constexpr double kPio2_1 = 0x1.921fb54400000p+0;
constexpr double kPio2_2 = 0x1.0b4611a600000p-34;
constexpr double kPio2_3 = 0x1.3198a2e037073p-69;
constexpr double kTwoOverPi = 0x1.45f306dc9c883p-1;
// pi / 2 = kPio2Hi + kPio2Lo (the double nearest and the rest).
constexpr double kPio2Hi = 0x1.921fb54442d18p+0;
constexpr double kPio2Lo = 0x1.1a62633145c07p-54;
// atan(1) = pi / 4 and atan(1/2), each as the double nearest and the rest.
constexpr double kPio4Hi = 0x1.921fb54442d18p-1;
constexpr double kPio4Lo = 0x1.1a62633145c07p-55;
constexpr double kAtanHalfHi = 0x1.dac670561bb4fp-2;
constexpr double kAtanHalfLo = 0x1.a2b7f222f65e2p-56;
// Beyond this |x| the product k kPio2_1 is no longer exact: the argument is first reduced modulo
// the double nearest 2 pi (an exact operation), deterministic but off by about |x| 4e-17.
constexpr double kReduceLimit = 0x1.8p+20;
constexpr double kTwoPi = 0x1.921fb54442d18p+2;
constexpr double kSqrtHalf = 0x1.6a09e667f3bcdp-1;

// exp(x) overflows above this and is below half the smallest subnormal below kExpUnderflow.
constexpr double kExpOverflow = 0x1.62e42fefa39efp+9;    // 709.78...
constexpr double kExpUnderflow = -0x1.74910d52d3052p+9;  // -745.13...

// 1/n!, n = 2..13: exp(r) - 1 = r + r^2 (1/2! + r (1/3! + ...)), |r| <= ln(2) / 2, where the
// first term left out, r^14 / 14!, is below 2^-57.
constexpr double kExpCoef[] = {
    0x1.0000000000000p-1,  0x1.5555555555555p-3,  0x1.5555555555555p-5,  0x1.1111111111111p-7,
    0x1.6c16c16c16c17p-10, 0x1.a01a01a01a01ap-13, 0x1.a01a01a01a01ap-16, 0x1.71de3a556c734p-19,
    0x1.27e4fb7789f5cp-22, 0x1.ae64567f544e4p-26, 0x1.1eed8eff8d898p-29, 0x1.6124613a86d09p-33,
};
// 1/(2k+1), k = 1..13: atanh(s) = s (1 + s^2/3 + s^4/5 + ...), and atan with alternating signs.
constexpr double kOddInv[] = {
    0x1.5555555555555p-2, 0x1.999999999999ap-3, 0x1.2492492492492p-3, 0x1.c71c71c71c71cp-4,
    0x1.745d1745d1746p-4, 0x1.3b13b13b13b14p-4, 0x1.1111111111111p-4, 0x1.e1e1e1e1e1e1ep-5,
    0x1.af286bca1af28p-5, 0x1.8618618618618p-5, 0x1.642c8590b2164p-5, 0x1.47ae147ae147bp-5,
    0x1.2f684bda12f68p-5,
};
// 1/n! for the sine (odd n = 3..19) and the cosine (even n = 2..20), |r| <= pi / 4 (+ rounding):
// the first terms left out, r^21 / 21! and r^22 / 22!, are below 2^-70.
constexpr double kSinCoef[] = {
    0x1.5555555555555p-3,  0x1.1111111111111p-7,  0x1.a01a01a01a01ap-13, 0x1.71de3a556c734p-19,
    0x1.ae64567f544e4p-26, 0x1.6124613a86d09p-33, 0x1.ae7f3e733b81fp-41, 0x1.952c77030ad4ap-49,
    0x1.2f49b46814157p-57,
};
constexpr double kCosCoef[] = {
    0x1.0000000000000p-1,  0x1.5555555555555p-5,  0x1.6c16c16c16c17p-10, 0x1.a01a01a01a01ap-16,
    0x1.27e4fb7789f5cp-22, 0x1.1eed8eff8d898p-29, 0x1.93974a8c07c9dp-37, 0x1.ae7f3e733b81fp-45,
    0x1.6827863b97d97p-53, 0x1.e542ba4020225p-62,
};

// sin(r) and cos(r) for |r| <= pi / 4 (a little more after rounding).
double sin_kernel(double r) {
    if (std::fabs(r) < 0x1p-27) return r;  // sin(r) = r - r^3/6 rounds to r; keeps -0
    const double z = r * r;
    const int n = (int)(sizeof kSinCoef / sizeof kSinCoef[0]);
    double p = kSinCoef[n - 1];
    for (int k = n - 2; k >= 0; --k) p = kSinCoef[k] - z * p;  // alternating signs
    return r - r * (z * p);
}
double cos_kernel(double r) {
    const double z = r * r;
    const int n = (int)(sizeof kCosCoef / sizeof kCosCoef[0]);
    double p = kCosCoef[n - 1];
    for (int k = n - 2; k >= 0; --k) p = kCosCoef[k] - z * p;
    return 1.0 - z * p;
}

// x = k pi/2 + r, |r| <= pi/4 (+ rounding); quadrant = k mod 4. x finite.
double reduce_pio2(double x, int* quadrant) {
    if (!(std::fabs(x) < kReduceLimit)) x = std::fmod(x, kTwoPi);
    const double k = std::floor(x * kTwoOverPi + 0.5);
    const double r = ((x - k * kPio2_1) - k * kPio2_2) - k * kPio2_3;
    double q = std::fmod(k, 4.0);
    if (q < 0) q += 4.0;
    *quadrant = (int)q;
    return r;
}

}  // namespace

double dffd_exp(double x) {
    if (x != x) return x + x;
    if (x > kExpOverflow) return kInf;
    if (x < kExpUnderflow) return 0.0;
    // x = k ln 2 + r, |r| <= ln(2) / 2 (+ rounding); exp(x) = 2^k exp(r).
    const double k = std::floor(x * kInvLn2 + 0.5);
    const double r = (x - k * kLn2Hi) - k * kLn2Lo;
    const int n = (int)(sizeof kExpCoef / sizeof kExpCoef[0]);
    double p = kExpCoef[n - 1];
    for (int i = n - 2; i >= 0; --i) p = kExpCoef[i] + r * p;
    const double em1 = r + r * (r * p);
    // ldexp is exact (one rounding when the result is subnormal).
    return std::ldexp(1.0 + em1, (int)k);
}

double dffd_log(double x) {
    if (x != x) return x + x;
    if (x < 0) return kNaN;
    if (x == 0) return -kInf;
    if (x == kInf) return x;
    // x = 2^e m, m in [sqrt(1/2), sqrt(2)) (frexp is exact, subnormals included);
    // log(m) = 2 atanh(s), s = (m - 1) / (m + 1), |s| <= 0.1716.
    int e = 0;
    double m = std::frexp(x, &e);
    if (m < kSqrtHalf) {
        m *= 2.0;
        --e;
    }
    const double f = m - 1.0;  // exact (Sterbenz)
    const double s = f / (2.0 + f);
    const double z = s * s;
    const int n = (int)(sizeof kOddInv / sizeof kOddInv[0]) - 2;  // to s^23 / 23: below 2^-60
    double p = kOddInv[n - 1];
    for (int i = n - 2; i >= 0; --i) p = kOddInv[i] + z * p;
    // 2 atanh(s) = 2 s + 2 s z p, and 2 s = f - s f = f - (h - s h), h = f^2 / 2: the exact f
    // leads and only the small correction is rounded (1 ulp near x = 1, not 2).
    const double h = 0.5 * f * f;
    const double log_m = f - (h - s * (h + 2.0 * z * p));
    const double de = (double)e;
    return de * kLn2Hi + (de * kLn2Lo + log_m);
}

double dffd_sin(double x) {
    if (!std::isfinite(x)) return x - x;  // NaN for NaN and the infinities
    int q = 0;
    const double r = reduce_pio2(x, &q);
    switch (q) {
        case 0: return sin_kernel(r);
        case 1: return cos_kernel(r);
        case 2: return -sin_kernel(r);
        default: return -cos_kernel(r);
    }
}

double dffd_cos(double x) {
    if (!std::isfinite(x)) return x - x;
    int q = 0;
    const double r = reduce_pio2(x, &q);
    switch (q) {
        case 0: return cos_kernel(r);
        case 1: return -sin_kernel(r);
        case 2: return -cos_kernel(r);
        default: return sin_kernel(r);
    }
}

double dffd_cbrt(double x) {
    if (x == 0 || !std::isfinite(x)) return x + x;  // +-0, +-inf, NaN
    // |x| = 2^(3j) m, m in [1/2, 4); cbrt(m) by Newton's iteration from the line through
    // (1/2, cbrt(1/2)) and (4, cbrt(4)), within 11% of it: six steps reach the rounding level.
    int e = 0;
    double m = std::frexp(std::fabs(x), &e);
    int r = e % 3;
    if (r < 0) r += 3;
    m = std::ldexp(m, r);
    e -= r;
    double y = 0x1.965fea53d6e3dp-1 + 0x1.d06d9e16ac71fp-3 * (m - 0.5);
    for (int i = 0; i < 6; ++i) y -= (y * y * y - m) / (3.0 * (y * y));
    y = std::ldexp(y, e / 3);
    return x < 0 ? -y : y;
}

double dffd_atan(double x) {
    if (x != x) return x + x;
    const double a = std::fabs(x);
    if (a < 0x1p-27) return x;  // atan(x) = x - x^3/3 rounds to x
    // atan(a) = pi/2 - atan(1/a) for a > 1. Then atan(b) = atan(c) + atan((b - c) / (1 + b c))
    // with c = 0, 1/2 or 1 leaves |u| <= 1/4 for the series (to u^27 / 27: below 2^-60).
    const bool inverted = a > 1;
    const double b = inverted ? 1.0 / a : a;
    double u = b, c_hi = 0.0, c_lo = 0.0;
    if (b > 0.75) {
        u = (b - 1.0) / (b + 1.0);
        c_hi = kPio4Hi;
        c_lo = kPio4Lo;
    } else if (b > 0.25) {
        u = (b - 0.5) / (1.0 + 0.5 * b);
        c_hi = kAtanHalfHi;
        c_lo = kAtanHalfLo;
    }
    const double z = u * u;
    const int n = (int)(sizeof kOddInv / sizeof kOddInv[0]);
    double p = kOddInv[n - 1];
    for (int i = n - 2; i >= 0; --i) p = kOddInv[i] - z * p;
    double res = c_hi + (c_lo + (u - u * (z * p)));
    if (inverted) res = (kPio2Hi - res) + kPio2Lo;
    return x < 0 ? -res : res;
}

double dffd_asin(double x) {
    if (x != x) return x + x;
    const double a = std::fabs(x);
    if (a > 1) return kNaN;
    if (a < 0x1p-27) return x;
    // asin(a) = atan(a / sqrt(1 - a^2)), with 1 - a^2 = (1 - a)(1 + a) (1 - a exact for a >= 1/2).
    const double res = a == 1 ? kPio2Hi : dffd_atan(a / std::sqrt((1.0 - a) * (1.0 + a)));
    return x < 0 ? -res : res;
}

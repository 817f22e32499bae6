/* dffd: elementary functions that give the same bits on every machine.
 *
 * The C library's exp, log, sin, cos, cbrt and asin are not the same function everywhere: their
 * last bit depends on the library's build for the processor. Measured on Debian 12 (glibc 2.36)
 * over 10^6 arguments each: exp, log, sin, cos and asin differ by one unit in the last place
 * (ulp) for 14 (log) to 699 (exp) of them between an x86-64 processor with FMA (which glibc
 * then uses, as it does on AArch64) and one without (or 32-bit ARM); cbrt differs for 195081 of
 * them, by up to 4 ulp, between x86-64 and AArch64. A last bit that differs in a robust weight
 * exp(-r / s) changes a fit's result. The core (and the CLI's synth) call these instead.
 *
 * Each one is a fixed sequence of IEEE-754 double operations (+ - * / sqrt, and exact ones:
 * floor, frexp, ldexp, fmod), compiled without FMA contraction (DFFD_FP_FLAGS), so it rounds the
 * same way on every target with IEEE double arithmetic. They are not correctly rounded; the
 * largest errors over 2 x 10^6 arguments against long double (tests/test_detmath.cpp checks
 * them): exp, log and cbrt 1.0 ulp, sin and cos 1.5 (|x| <= 10; 2.3 up to 1.5e6), atan 1.7,
 * asin 3.3. sin and cos reduce their argument with a three-part pi/2 (Cody & Waite), exact up to
 * |x| = 1.5e6; beyond, the argument is first taken modulo the double nearest 2 pi, which stays
 * deterministic but is off by about |x| 4e-17. NaN in, NaN out; infinities and zeros as C's.
 */
#ifndef DFFD_DETMATH_H
#define DFFD_DETMATH_H

#ifdef __cplusplus
extern "C" {
#endif

double dffd_exp(double x);
double dffd_log(double x);
double dffd_sin(double x);
double dffd_cos(double x);
double dffd_cbrt(double x);
double dffd_atan(double x);
double dffd_asin(double x);

#ifdef __cplusplus
}
#endif

#endif

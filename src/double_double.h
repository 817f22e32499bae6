// dffd internal: double-double arithmetic (about 106 significant bits), for the few
// constructions whose conditioning defeats plain doubles (circumcentres of near-degenerate
// tetrahedra). Error-free transformations: Knuth's TwoSum and Dekker's product with Veltkamp's
// split (Dekker, "A floating-point technique for extending the available precision", Numer.
// Math. 18, 1971). No fused multiply-add, so the bits are the same on every IEEE machine.
#ifndef DFFD_DOUBLE_DOUBLE_H
#define DFFD_DOUBLE_DOUBLE_H

namespace dffd {
namespace dd {

struct DD {
    double hi, lo;
};

inline DD two_sum(double a, double b) {
    const double s = a + b;
    const double bb = s - a;
    const double e = (a - (s - bb)) + (b - bb);
    return {s, e};
}

inline DD quick_two_sum(double a, double b) {
    const double s = a + b;
    return {s, b - (s - a)};
}

inline void split(double a, double* hi, double* lo) {
    const double c = 134217729.0 * a;  // 2^27 + 1
    const double big = c - a;
    *hi = c - big;
    *lo = a - *hi;
}

inline DD two_prod(double a, double b) {
    const double p = a * b;
    double ah, al, bh, bl;
    split(a, &ah, &al);
    split(b, &bh, &bl);
    const double e = ((ah * bh - p) + ah * bl + al * bh) + al * bl;
    return {p, e};
}

inline DD add(DD a, DD b) {
    DD s = two_sum(a.hi, b.hi);
    DD t = two_sum(a.lo, b.lo);
    s.lo += t.hi;
    s = quick_two_sum(s.hi, s.lo);
    s.lo += t.lo;
    return quick_two_sum(s.hi, s.lo);
}

inline DD neg(DD a) { return {-a.hi, -a.lo}; }
inline DD sub(DD a, DD b) { return add(a, neg(b)); }

inline DD mul(DD a, DD b) {
    DD p = two_prod(a.hi, b.hi);
    p.lo += a.hi * b.lo + a.lo * b.hi;
    return quick_two_sum(p.hi, p.lo);
}

inline DD div(DD a, DD b) {
    const double q1 = a.hi / b.hi;
    DD r = sub(a, mul(b, DD{q1, 0.0}));
    const double q2 = r.hi / b.hi;
    r = sub(r, mul(b, DD{q2, 0.0}));
    const double q3 = r.hi / b.hi;
    DD q = quick_two_sum(q1, q2);
    return add(q, DD{q3, 0.0});
}

// The exact difference a - b (barring overflow) as a double-double.
inline DD diff(double a, double b) { return two_sum(a, -b); }

// 3-vectors of double-doubles: x . y, and r = x X y.
inline DD dot(const DD* x, const DD* y) { return add(add(mul(x[0], y[0]), mul(x[1], y[1])), mul(x[2], y[2])); }
inline void cross(const DD* x, const DD* y, DD* r) {
    r[0] = sub(mul(x[1], y[2]), mul(x[2], y[1]));
    r[1] = sub(mul(x[2], y[0]), mul(x[0], y[2]));
    r[2] = sub(mul(x[0], y[1]), mul(x[1], y[0]));
}

}  // namespace dd
}  // namespace dffd

#endif

/* The one-call fit from C (dffd/simple.h): an icosahedron fitted to the same icosahedron stretched
 * by (1.25, 1, 0.8), observed at its vertices and face centres; the control mesh is the
 * icosahedron 15% larger. Prints the RMS vertex error to the stretched shape before and after,
 * and exits 0 when the fit cut it below a quarter (ctest example_fit_simple_c). */
#include <math.h>
#include <stdio.h>

#include "dffd/simple.h"

#define T 1.6180339887498949
static const double model[12 * 3] = {-1, T, 0, 1, T, 0, -1, -T, 0, 1, -T, 0, 0, -1, T, 0, 1, T,
                                     0, -1, -T, 0, 1, -T, T, 0, -1, T, 0, 1, -T, 0, -1, -T, 0, 1};
static const uint32_t tri[20 * 3] = {0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11, 1, 5, 9, 5, 11, 4, 11, 10, 2,
                                     10, 7, 6, 7, 1, 8, 3, 9, 4, 3, 4, 2, 3, 2, 6, 3, 6, 8, 3, 8, 9, 4, 9, 5,
                                     2, 4, 11, 6, 2, 10, 8, 6, 7, 9, 8, 1};

static double rms(const double* a, const double* b, int n) {
    double s = 0;
    for (int i = 0; i < 3 * n; ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
    return sqrt(s / n);
}

int main(void) {
    const double stretch[3] = {1.25, 1.0, 0.8};
    double control[12 * 3], truth[12 * 3], points[32 * 3], fitted[12 * 3];
    for (int i = 0; i < 36; ++i) {
        control[i] = 1.15 * model[i];
        truth[i] = points[i] = stretch[i % 3] * model[i];
    }
    for (int f = 0; f < 20; ++f) /* the stretched face centres */
        for (int a = 0; a < 3; ++a)
            points[3 * (12 + f) + a] = (truth[3 * tri[3 * f] + a] + truth[3 * tri[3 * f + 1] + a] +
                                        truth[3 * tri[3 * f + 2] + a]) / 3;

    dffd_fit_data data;
    dffd_fit_data_default(&data);
    data.points = points;
    data.n_points = 32;
    dffd_simple_options opt;
    dffd_simple_options_default(&opt); /* the defaults of `dffd fit` */
    opt.threads = 1;
    opt.lambda_auto = 0;
    opt.fit.lambda = 0.01;
    dffd_error err;
    dffd_status s = dffd_fit_simple(model, 12, tri, 20, control, 12, tri, 20, &data, &opt, fitted, &err);
    if (s != DFFD_OK) {
        fprintf(stderr, "fit failed: %s: %s\n", dffd_status_str(s), err.message);
        return 1;
    }
    const double before = rms(model, truth, 12), after = rms(fitted, truth, 12);
    printf("rms vertex error to the stretched icosahedron: before %.4f after %.4f\n", before, after);
    return after < 0.25 * before ? 0 : 1;
}

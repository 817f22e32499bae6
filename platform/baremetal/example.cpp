// dffd on a device: a tiny problem from static arrays, frozen and fitted in one static buffer,
// with no heap, no files and no threads. The model is an icosahedron (12 vertices), the control
// mesh the same icosahedron 15% larger (the freeze adds its 8 box corners), the data the
// icosahedron stretched by (1.25, 1, 0.8): vertices and face centres. It prints the fitted vertices'
// hash (FNV-1a of their bytes) and the RMS distance to the target, in integers, so that the
// output is the same text on every target, and returns 0 on success: the fit must have cut the
// RMS vertex error to the target below a quarter (0.35 to 0.07 units now). The expected output is
// committed beside it (example_expected.txt); ctest baremetal_example compares the two.
//
// Built for the host by the test suite (ctest baremetal_example) and for arm-none-eabi by
// tools/run.sh baremetal, which runs it under qemu-arm and compares the two outputs.
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "dffd/problem.h"
#include "platform_baremetal.h"

namespace {

const double kT = 1.6180339887498949;  // the golden ratio
const double kModel[12 * 3] = {-1, kT, 0, 1, kT, 0, -1, -kT, 0, 1, -kT, 0, 0, -1, kT, 0, 1, kT,
                               0, -1, -kT, 0, 1, -kT, kT, 0, -1, kT, 0, 1, -kT, 0, -1, -kT, 0, 1};
const uint32_t kModelTri[20 * 3] = {0, 11, 5, 0, 5,  1, 0, 1, 7, 0, 7,  10, 0, 10, 11, 1, 5, 9, 5, 11,
                                    4, 11, 10, 2, 10, 7, 6, 7, 1, 8, 3,  9,  4, 3,  4,  2, 3, 2, 6, 3,
                                    6, 8,  3,  8, 9,  4, 9, 5, 2, 4, 11, 6,  2, 10, 8,  6, 7, 9, 8, 1};
const double kStretch[3] = {1.25, 1.0, 0.8};
const uint32_t kObservations = 12 + 20;

// Everything the core needs, in one static buffer (dffd_problem_size says how much: main checks).
alignas(16) unsigned char g_arena[160 * 1024];
double g_control[12 * 3];
double g_points[3 * kObservations];
double g_displacements[3 * 20];
double g_fitted[3 * 12];
dffd_fit_report g_report;

void print_line(const char* line, void*) { fputs(line, stdout); }

}  // namespace

int main() {
    dffd_platform_set_log(print_line, nullptr);
    for (uint32_t i = 0; i < 36; ++i) g_control[i] = 1.15 * kModel[i];
    for (uint32_t v = 0; v < 12; ++v)
        for (int k = 0; k < 3; ++k) g_points[3 * v + k] = kStretch[k] * kModel[3 * v + k];
    for (uint32_t t = 0; t < 20; ++t)
        for (int k = 0; k < 3; ++k) {
            double c = 0.0;
            for (int i = 0; i < 3; ++i) c += kModel[3 * kModelTri[3 * t + i] + k];
            g_points[3 * (12 + t) + k] = kStretch[k] * c / 3.0;
        }
    const dffd_problem_limits limits{12, 20, 12, 20, kObservations, 0, 0, 1, 0, 0, 0};
    const size_t need = dffd_problem_size(&limits);
    if (need == 0 || need > sizeof g_arena) {
        dffd_platform_log("arena: %lu bytes needed, %lu given\n", (unsigned long)need, (unsigned long)sizeof g_arena);
        return 1;
    }
    dffd_arena arena;
    dffd_arena_init(&arena, g_arena, sizeof g_arena);
    static dffd_problem p;
    dffd_status st = dffd_problem_init(&p, &arena, &limits);
    if (st == DFFD_OK) st = dffd_freeze(&p.binding, &p.sibson, kModel, 12, kModelTri, 20, g_control, 12, nullptr, nullptr);
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    o.iterations = 5;
    o.lambda = 1e-4;  // a stretch of 25% of the model's size: the regulariser must give way
    dffd_fit_data data;
    dffd_fit_data_default(&data);
    data.points = g_points;
    data.n_points = kObservations;
    if (st == DFFD_OK)
        st = dffd_fit_run(&p.fit, &p.binding, kModelTri, 20, &data, &o, g_displacements, g_fitted, &g_report);
    if (st != DFFD_OK) {
        dffd_platform_log("failed: %s\n", dffd_status_str(st));
        return 1;
    }
    uint64_t h = 1469598103934665603ull;
    const unsigned char* bytes = (const unsigned char*)g_fitted;
    for (size_t i = 0; i < sizeof g_fitted; ++i) h = (h ^ bytes[i]) * 1099511628211ull;
    double before = 0.0, after = 0.0;
    for (uint32_t v = 0; v < 12; ++v)
        for (int k = 0; k < 3; ++k) {
            const double target = kStretch[k] * kModel[3 * v + k];
            before += (kModel[3 * v + k] - target) * (kModel[3 * v + k] - target);
            after += (g_fitted[3 * v + k] - target) * (g_fitted[3 * v + k] - target);
        }
    dffd_platform_log("dffd bare-metal example: arena %lu of %lu bytes, %u iterations\n",
                      (unsigned long)arena.high_water, (unsigned long)sizeof g_arena, (unsigned)g_report.iterations);
    dffd_platform_log("vertex rms to the target: before %ld, after %ld (micro-units)\n",
                      (long)llround(1e6 * sqrt(before / 12)), (long)llround(1e6 * sqrt(after / 12)));
    dffd_platform_log("fitted vertices fnv1a %08lx%08lx\n", (unsigned long)(h >> 32), (unsigned long)(h & 0xffffffffu));
    if (!(after < 0.25 * before)) {  // the fit must bring the vertices well towards the target
        dffd_platform_log("failed: the fit did not lower the vertex error enough\n");
        return 1;
    }
    return 0;
}

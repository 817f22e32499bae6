// The C API's side of the Python overhead benchmark (bench/bench_python.py): times the one-call
// fit (dffd_fit_simple, dffd/simple.h) on files, as the module's dffd.fit runs it, and prints one
// time per repeat. bench_python.py runs it in blocks interleaved with the same fit through Python.
//
//   bench_fit_simple MODEL CONTROL POINTS --config default|paper --threads N --repeats R [--serve]
//   bench_fit_simple --header          the CSV header line (machine, compiler, flags, commit)
//
// Prints "seconds S" per timed repeat (one untimed run first) and "vertices_hash H" (FNV-1a of
// the fitted vertices' bytes, which bench_python.py compares with Python's). --serve: one timed
// fit per line read from stdin (its time printed and flushed at once), until the end of the
// input: the Python side alternates with it fit by fit.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "bench_common.h"
#include "dffd/io/mesh.h"
#include "dffd/simple.h"

int main(int argc, char** argv) {
    if (argc == 2 && std::strcmp(argv[1], "--header") == 0) {
        std::printf("%s\n", bench::header_line().c_str());
        return 0;
    }
    if (argc < 4) {
        std::fprintf(stderr, "usage: bench_fit_simple MODEL CONTROL POINTS [--config default|paper] [--threads N] "
                             "[--repeats R] | --header\n");
        return 2;
    }
    std::string config = "default";
    uint32_t threads = 1;
    int repeats = 5;
    bool serve = false;
    for (int i = 4; i < argc; i += 2) {
        if (std::strcmp(argv[i], "--serve") == 0) {
            serve = true;
            --i;
            continue;
        }
        if (i + 1 >= argc) return std::fprintf(stderr, "bench_fit_simple: %s needs a value\n", argv[i]), 2;
        if (std::strcmp(argv[i], "--config") == 0) config = argv[i + 1];
        else if (std::strcmp(argv[i], "--threads") == 0) threads = (uint32_t)std::atoi(argv[i + 1]);
        else if (std::strcmp(argv[i], "--repeats") == 0) repeats = std::atoi(argv[i + 1]);
        else return std::fprintf(stderr, "bench_fit_simple: unknown option %s\n", argv[i]), 2;
    }
    dffd_io::Mesh model, control, points;
    std::string err;
    if (!dffd_io::read_mesh(argv[1], model, err) || !dffd_io::read_mesh(argv[2], control, err) ||
        !dffd_io::read_points(argv[3], points, err))
        return std::fprintf(stderr, "bench_fit_simple: %s\n", err.c_str()), 3;
    dffd_fit_data data;
    dffd_fit_data_default(&data);
    data.points = points.xyz.data();
    data.n_points = (uint32_t)points.vertex_count();
    dffd_simple_options o;
    dffd_simple_options_default(&o);
    o.threads = threads;
    if (config == "paper") {  // the paper's setting (Fig. 6(b)): one level, exp weights, lambda 1, 3 iterations
        o.n_levels = 1;
        o.fit.kernel = DFFD_FIT_KERNEL_EXP;
        o.fit.fold_guard = DFFD_FIT_FOLDS_ALLOW;
        o.fit.isolated_factor = 0;
        o.lambda_auto = 0;
        o.fit.lambda = 1.0;
        o.n_iterations = 1;
        o.iterations[0] = 3;
    } else if (config != "default") {
        return std::fprintf(stderr, "bench_fit_simple: --config must be default or paper\n"), 2;
    }
    std::vector<double> out(model.xyz.size());
    char line[64];
    for (int r = -1; serve || r < repeats; ++r) {
        if (serve && r >= 0 && !std::fgets(line, sizeof line, stdin)) break;
        dffd_error e;
        const double t0 = bench::now();
        const dffd_status s = dffd_fit_simple(model.xyz.data(), (uint32_t)model.vertex_count(), model.tri.data(),
                                              (uint32_t)model.triangle_count(), control.xyz.data(),
                                              (uint32_t)control.vertex_count(), control.tri.data(),
                                              (uint32_t)control.triangle_count(), &data, &o, out.data(), &e);
        const double t = bench::now() - t0;
        if (s != DFFD_OK) return std::fprintf(stderr, "bench_fit_simple: %s: %s\n", dffd_status_str(s), e.message), 5;
        if (r >= 0) std::printf("seconds %.9f\n", t);
        std::fflush(stdout);
    }
    uint64_t h = 1469598103934665603ull;
    const unsigned char* p = reinterpret_cast<const unsigned char*>(out.data());
    for (size_t i = 0; i < out.size() * sizeof(double); ++i) h = (h ^ p[i]) * 1099511628211ull;
    std::printf("vertices_hash %016llx\n", (unsigned long long)h);
    return 0;
}

// The one-call fit from C++ (dffd::Fitter, dffd/fitter.hpp) on files read by dffd::io: the same
// fit as `dffd fit MODEL CONTROL SCAN -o OUT` with its defaults, the same bytes (ctest
// example_fit_simple checks both, and that the README shows the lines below).
#include <cstdio>
#include <string>

#include "dffd/fitter.hpp"
#include "dffd/io/mesh.h"

int main(int argc, char** argv) {  // fit_simple MODEL CONTROL SCAN OUT.obj
    dffd_io::Mesh model, control, scan;
    std::string err;
    if (argc != 5 || !dffd_io::read_mesh(argv[1], model, err) || !dffd_io::read_mesh(argv[2], control, err) ||
        !dffd_io::read_points(argv[3], scan, err))
        return std::fprintf(stderr, "%s\n", err.c_str()), 3;
    dffd_fit_data data;
    dffd_fit_data_default(&data);
    data.points = scan.xyz.data();
    data.n_points = (uint32_t)scan.vertex_count();
    dffd::Fitter fitter;  // fitter.options(): lambda, iterations per level, kernel, levels, threads, ...
    if (fitter.run(model.xyz.data(), (uint32_t)model.vertex_count(), model.tri.data(), (uint32_t)model.triangle_count(),
                   control.xyz.data(), (uint32_t)control.vertex_count(), control.tri.data(),
                   (uint32_t)control.triangle_count(), data) != DFFD_OK)
        return std::fprintf(stderr, "fit: %s\n", fitter.message().c_str()), 5;
    model.xyz.assign(fitter.vertices(), fitter.vertices() + model.xyz.size());
    return dffd_io::write_mesh(argv[4], model, err) ? 0 : 7;
}

// Shared pieces of the benchmarks: input distributions, timing statistics, the CSV header.
#ifndef DFFD_BENCH_COMMON_H
#define DFFD_BENCH_COMMON_H

#include <cstdint>
#include <string>
#include <vector>

#include "dffd/io/mesh.h"

namespace bench {

// Deterministic point sets (same numbers on every machine).
std::vector<double> uniform_points(uint32_t n, uint64_t seed);    // in [0,1)^3
std::vector<double> clustered_points(uint32_t n, uint64_t seed);  // 20 Gaussian blobs
std::vector<double> sphere_points(uint32_t n, uint64_t seed);     // near a sphere's surface
std::vector<double> make_points(const std::string& distribution, uint32_t n, uint64_t seed);

struct Stats {
    double median = 0, min = 0, max = 0;
};
Stats summarize(std::vector<double> seconds);

// "# machine=... cpus=... compiler=... flags=... commit=... date=..." (commit from DFFD_COMMIT
// in the environment).
std::string header_line();

double now();

// "1,2,5" -> {1, 2, 5} (stops at the first item that is not a number).
std::vector<uint32_t> parse_list(const char* s);
std::vector<double> parse_doubles(const char* s);

// How many timed repeats fit in `budget` seconds when one run took `first` seconds, within
// [lo, hi]: small cases are repeated more, so that their medians mean something.
int repeats_for(double first, double budget, int lo, int hi);

// Midpoint subdivision: every triangle into four, the new vertices at the edges' midpoints
// (the shape is unchanged; vertices, in order: the old ones, then one per edge in order of first
// use). About four times the vertices and exactly four times the triangles.
dffd_io::Mesh subdivide(const dffd_io::Mesh& m);

// One Laplacian smoothing step: every vertex moved halfway to the mean of its neighbours. Used
// after subdivide() to leave the flat pieces' planes (a subdivided mesh has many coplanar
// vertices, which a control mesh simplified from it inherits: degenerate for the Delaunay
// predicates, and not what a smooth surface gives).
dffd_io::Mesh smooth(const dffd_io::Mesh& m);

// The automatic control mesh (dffd_simplify, default options) of about `target` vertices.
bool control_mesh(const dffd_io::Mesh& model, uint32_t target, std::vector<double>& xyz,
                  std::vector<uint32_t>& tri, std::string& err);

// Least-squares slope of log(y) against log(x) over the points with x, y > 0 (NaN if fewer
// than two): the growth exponent of a scaling curve.
double loglog_slope(const std::vector<double>& x, const std::vector<double>& y);

}  // namespace bench

#endif

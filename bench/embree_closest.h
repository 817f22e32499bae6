// Embree 3 as the closest-point peer of bench_closest: rtcPointQuery over the same triangles,
// with a closest-point callback that does what ours does (the closest point of one triangle,
// the query's radius shrunk to it). Embree keeps its vertices and its traversal in float; the
// callback evaluates each triangle in float too, as Embree's own closest-point tutorial does,
// so the distances it returns carry float rounding: bench_closest prints the largest
// disagreement with our exact answers. Only built when libembree-dev is installed.
#ifndef DFFD_BENCH_EMBREE_CLOSEST_H
#define DFFD_BENCH_EMBREE_CLOSEST_H

#include <cstdint>
#include <string>

namespace bench {

struct EmbreeScene;

std::string embree_version();

// Builds Embree's BVH over the triangles (vertices converted to float). nullptr with err on failure.
EmbreeScene* embree_build(const double* xyz, uint32_t n_vertices, const uint32_t* triangles, uint32_t n_triangles,
                          std::string& err);
void embree_free(EmbreeScene* s);

// For each of the n queries (3 doubles each, converted to float): the closest triangle and the
// distance to it (computed in float, returned as double).
void embree_closest(const EmbreeScene* s, const double* queries, uint32_t n, uint32_t* triangle, double* distance);

}  // namespace bench

#endif

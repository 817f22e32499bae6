// How well a fitted surface matches a target surface, for the accuracy suite (bench_suite):
// the symmetric surface distance over the region the data covers, and the inverted triangles.
//
// Both surfaces are sampled uniformly by area (a fixed sequence: the same samples on every
// machine) and every sample is sent to the other surface's exact closest point (the core's
// closest-facet structure, closest.h). A sample counts when
//   - target -> model: it lies in the covered region of the target, and its closest model point
//     is not on the model's open boundary;
//   - model -> target: its closest target point lies in the covered region and not on the
//     target's open boundary.
// The boundary rule keeps out the parts one surface has and the other lacks (the generic head's
// neck below a target cut at the neck; a lion's mane beyond the model's edge): there the closest
// point runs to the other's rim. The covered region is the caller's: the suite's scans drop the
// back of the head, so the part of the target they leave is the region the fit can be judged on.
#ifndef DFFD_BENCH_SURFACE_METRICS_H
#define DFFD_BENCH_SURFACE_METRICS_H

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "dffd/closest.h"

namespace bench {

// A triangle mesh with its exact closest-point structure and its open boundary.
class Surface {
public:
    bool build(const std::vector<double>& xyz, const std::vector<uint32_t>& tri, std::string& err);
    // The closest point on the surface; on_boundary: it lies on an edge used by one triangle (or a
    // vertex of such an edge).
    void closest(const double q[3], double point[3], double& distance, bool& on_boundary) const;
    // n points uniform by area (fixed seed: the same on every machine).
    std::vector<double> sample(uint32_t n, uint64_t seed) const;
    const std::vector<double>& xyz() const { return xyz_; }
    const std::vector<uint32_t>& tri() const { return tri_; }

private:
    std::vector<double> xyz_;
    std::vector<uint32_t> tri_;
    std::vector<unsigned char> mem_;
    dffd_closest closest_{};
    std::vector<uint8_t> boundary_vertex_;
    std::vector<uint8_t> boundary_edge_;  // 3 per triangle: edge k joins vertices k and k+1
};

struct SurfaceDistance {
    double mean = 0;         // over both directions' counted samples
    double p95 = 0;          // their 95th percentile
    double mean_target = 0;  // target -> model alone
    double mean_model = 0;   // model -> target alone
    uint32_t counted = 0;    // samples counted, both directions
};

// covered(p): whether a point p of the target surface is in the region the data covers.
SurfaceDistance surface_distance(const Surface& model, const Surface& target,
                                 const std::function<bool(const double*)>& covered, uint32_t samples,
                                 uint64_t seed);

// Triangles whose normal turned by more than 90 degrees between rest and fitted (or that lost
// their area).
uint32_t inverted_triangles(const std::vector<double>& rest, const std::vector<double>& fitted,
                            const std::vector<uint32_t>& tri);

}  // namespace bench

#endif

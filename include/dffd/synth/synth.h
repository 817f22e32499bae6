// Synthetic scans with a known truth: the demo's data, the fit benchmarks' scenario, and
// `dffd synth`. The truth is the model deformed by a smooth warp that no DFFD of a coarse control
// mesh reproduces (two waves and a bump) and, optionally, moved by a rigid misalignment; the scan
// is sampled uniformly on the truth's surface, with Gaussian noise, a missing region (the back of
// the head) and uniform outliers in the box. Deterministic: the same numbers on every machine
// (splitmix64, rng.h, and the core's elementary functions, dffd/detmath.h). Outside the core, in
// dffd_synth (the dffd::synth library).
#ifndef DFFD_SYNTH_SYNTH_H
#define DFFD_SYNTH_SYNTH_H

#include <cstdint>
#include <string>
#include <vector>

#include "dffd/io/mesh.h"

namespace dffd_synth {

struct SynthOptions {
    uint32_t points = 20000;  // samples drawn on the surface (before the missing region is cut)
    double noise = 0.005;     // standard deviation per coordinate, fraction of L
    double outliers = 0.2;    // outliers added, fraction of the surface points kept
    double warp = 0.03;       // warp amplitude, fraction of L
    bool missing_back = true; // drop the back (+x of the box centre by more than 0.05 L)
    bool misalign = true;     // rotate 8 degrees about a tilted axis, scale 1.04, shift 3% of L
    uint32_t seed = 1;
};

struct SynthResult {
    std::vector<double> scan;  // 3 per point: the surface points, then the outliers
    dffd_io::Mesh truth;                // the model's vertices and faces, warped and moved
    size_t surface = 0;        // surface points kept
    size_t outliers = 0;
    double L = 0;              // the model's bounding-box diagonal
};

// L: the diagonal of the model's bounding box. false with err for a model without extent/area.
bool synth_scan(const dffd_io::Mesh& model, const SynthOptions& o, SynthResult& out, std::string& err);

// The warp alone (no misalignment), for one point of a model whose box has centre c and
// diagonal L.
void synth_warp(const double c[3], double L, double amplitude, const double p[3], double out[3]);

}  // namespace dffd_synth

#endif

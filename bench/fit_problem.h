// The fit benchmarks' scenario and the pieces a peer solver needs to solve the very same problem:
// the generic head, an automatic control mesh, its binding, a synthetic scan of the head warped
// (no misalignment: the fit alone is timed), and the fit's own attachment step (src/fit/: closest
// facet, residual direction, residual, robust weight) and deform, so that a peer sees the same
// residuals and Jacobians as dffd_fit_run.
#ifndef DFFD_BENCH_FIT_PROBLEM_H
#define DFFD_BENCH_FIT_PROBLEM_H

#include <cstdint>
#include <string>
#include <vector>

#include "dffd/dffd.h"
#include "dffd/fit.h"
#include "dffd/io/mesh.h"

namespace bench {

struct FitScenario {
    dffd_io::Mesh model;
    dffd_io::Mesh truth;
    std::vector<double> control;         // control-mesh vertices, 3 each
    std::vector<uint32_t> control_tri;   // control-mesh triangles
    std::vector<unsigned char> binding_mem;
    dffd_binding binding;
    std::vector<double> scan;            // shuffled: any prefix keeps the outlier fraction
    double L = 0;
    double centre[3] = {0, 0, 0};
};

// Loads the head, makes the control mesh (about `controls` vertices) and the binding, and a scan
// of at least max(`max_points`, 10^5) points (surface + 20% outliers, noise 0.5%, back missing),
// shuffled: the first n points are the same whatever max_points. subdivisions: the model's
// triangles split 1-to-4 at their edges' midpoints that many times first (for more controls than
// the model has vertices).
bool make_fit_scenario(const std::string& model_path, uint32_t controls, uint32_t max_points, FitScenario& s,
                       std::string& err, uint32_t subdivisions = 0);

// The normal matrices' envelope of the scenario: the blocks its fit limits need
// (dffd_fit_envelope_blocks); 0 if it cannot be planned.
uint64_t envelope_blocks(const FitScenario& s);

// The model deformed by the fit's current state (after a run; in its progress callback, the state
// after that iteration's solve), by the fit's own deform; and the RMS over the vertices of a model's
// distance to the truth (the scan's source: same vertices), input units.
void fit_vertices(const dffd_fit* f, const dffd_binding* b, std::vector<double>& verts);
double vertex_rms_to_truth(const FitScenario& s, const std::vector<double>& verts);

// Attachments of n points to the model deformed by S (normalised displacements of the m mesh
// controls): the fit's own (dffd::fit::attach_at), in the points' order.
struct Attachments {
    std::vector<uint32_t> tri;
    std::vector<double> bary, normal, r, w;  // 3, 3, 1, 1 per point; r normalised
    std::vector<double> verts;               // the deformed model, input units
    double median = 0, rms = 0;              // distances, input units
};
struct Attacher {
    std::vector<unsigned char> mem;
    dffd_fit fit;  // the fit whose attachment step is run
    // For the scenario's binding and up to max_points points.
    bool init(const FitScenario& s, uint32_t max_points);
    // exp_weights: w = exp(-|r| / median); else 1.
    bool attach(const FitScenario& s, const double* S, const double* points, uint32_t n, bool exp_weights,
                Attachments& a);
};

}  // namespace bench

#endif

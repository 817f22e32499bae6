// dffd internal: the fit's working memory and the phases of a run (include/dffd/fit.h has the
// cost and the method). One header for the fit's sources:
//   fit.cpp        the arena layout, the inputs' checks and normalisation, the outer iterations
//                  and the Levenberg-Marquardt steps, the public calls;
//   attach.cpp     the attachment of the attractors to the model, their distances and weights;
//   assemble.cpp   the normal equations (3D terms from the attachments, the 2D term), the cost
//                  and the gradient, the passes over the stored matrices;
//   stiffness.cpp  the cotangent stiffness of the control mesh;
//   order.cpp      the controls' reverse Cuthill-McKee order, the envelope storage and its
//                  Cholesky factorisation (its kernels: envelope_kernels.h).
// Tests and benchmarks include it to read the attachments and the matrices (dffd_fit.work).
#ifndef DFFD_FIT_INTERNAL_H
#define DFFD_FIT_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "deform.h"
#include "dffd/closest.h"
#include "dffd/fit.h"
#include "tasks.h"

// The fit's working memory, carved from the arena by dffd_fit_init (dffd_fit.work), and the
// normalisation of the last run or linearisation. Vectors of "3m" hold 3 values per control-mesh
// vertex (m of them) in the controls' order unless said otherwise; the arrays are sized by the
// limits.
struct dffd_fit_work {
    dffd_closest closest;   // the current model's closest-point hierarchy
    // What the last attachment pass left, for the options' warm_start: its hierarchy's facets and
    // vertices and its attractors (0 when none is usable); the attractors' order and last
    // triangles (order, hit_tri) stay from it.
    uint32_t warm_points, warm_facets, warm_vertices;
    uint32_t warm_kept;              // of warm_points, those attached (the others isolated)
    double warm_isolated_factor;     // the isolated filter's options at that pass
    uint32_t warm_isolated_k;
    uint32_t max_controls;  // the limits': the stride of the per-worker scratch below
    uint32_t workers;       // per-worker scratch copies (the limits' max_workers, at least 1)
    uint64_t cap_blocks;    // 3 x 3 blocks the normal matrices can hold (the limits')

    // The last run's problem: m control-mesh vertices (3 m unknowns), coordinates normalised as
    // (x - centre) / L, L the diagonal of the model's bounding box and centre its centre.
    uint32_t m;
    double L;
    double centre[3];

    // Model and state.
    double* verts;      // the deformed model, input units, 3 per vertex
    double* state;      // S, normalised
    double* lin_point;  // S0: the state the 3D terms are linearised at (the outer iteration's start)
    double* gradient;   // the Levenberg-Marquardt step's gradient at S
    double* step;       // its step
    double* candidate;  // S + step, whose cost decides whether the step is taken
    double* damping;    // D: the damping scale (the diagonal of the undamped matrix, floored)

    // The normal matrices, symmetric, stored as their lower envelopes in the factorisation's
    // order (rows and columns by pos), packed by rows: row R holds columns fenv[R] .. R, from
    // row_off[R] (dffd_fit_normal_matrix expands H). During the assembly both hold 3 x 3 blocks
    // (6 distinct entries each), packed by block rows the same way (block_off, bfirst).
    double* H;          // A^T W A of the current attachments (the 3D terms)
    double* factor;     // the matrix of a step, factorised in place (the assembly's scratch before)
    double* rhs;        // 3m: A^T W r0, r0 the residuals at S0
    uint64_t* row_off;  // 3m + 1: where each row of H and factor starts
    uint64_t* block_off;  // m + 1: where each block row starts
    uint32_t* bfirst;   // m: first block column of each block row (fenv / 3)
    uint32_t* fenv;     // 3m: first column of each row (its envelope)
    uint32_t* cover_end;  // 3m: the last row whose envelope reaches each column
    uint32_t* perm;     // m: the factorisation's order, position -> control (reverse Cuthill-McKee)
    uint32_t* pos;      // m: control -> position
    uint32_t* ctrl_scratch;  // m: the order's couplings per control; the stiffness' row cursors
    double* dperm;      // 3m, factorisation's order: S - S0
    double* perm_vec;   // 3m, factorisation's order: the step's right side, then the step
    double* Hd;         // 3m: the cost's row products H_r . (S - S0)

    // The stiffness matrix K by rows: row i is the entries k_start[i] .. k_start[i + 1] - 1, columns
    // increasing (the diagonal and the control mesh's edges: m + 6 per control triangle at most).
    uint32_t* k_start;  // m + 1
    uint32_t* k_col;
    double* k_val;

    // The assembly.
    double* facet_m;       // 9 per model triangle: sum w beta beta^T (6) and sum w r beta (3) of its face hits
    uint32_t* facet_list;  // the model triangles with face hits
    uint8_t* facet_used;   // per model triangle: in facet_list (all 0 between assemblies)
    uint8_t* folded;       // per model triangle: turned over at the outer iteration's start
    double* tri_stiff;     // per control triangle: its stiffness multiplier (DFFD_FIT_FOLDS_LOCAL)
    uint8_t* ctrl_hot;     // per control: in a newly folded triangle's rows (DFFD_FIT_FOLDS_LOCAL)
    uint32_t* edge_hits;   // the attachments on an edge or a vertex (the memory of sort_tmp)
    double* b_half;        // 2 x 3m: each half of the assembly's part of rhs
    // Per worker (max_controls each): a facet's merged Sibson rows (assemble.cpp, FacetRows).
    uint32_t* rows_ctrl;   // the controls, increasing
    uint32_t* rows_pos;    // their positions in the factorisation's order
    uint64_t* rows_base;   // their block rows' offsets (block_off - bfirst)
    double* rows_val;      // 3 per control: an attachment's combined row, or M U
    double* rows_U;        // 3 per control: the facet's U (each vertex's weight)

    // The attachments, in the attractors' Morton order: entry q is attractor order[q].
    uint32_t* order;     // the attractors in Morton order (queried in that order)
    uint32_t* sort_tmp;  // 2 per attractor: the sort's scratch
    uint32_t* hit_tri;   // attached triangle (the next pass's hint)
    uint8_t* hit_face;   // 1 for a face hit (the residual along the facet's normal)
    double* hit_bary;    // 3: barycentric coordinates of the closest point
    double* hit_n;       // 3: residual direction (unit)
    double* hit_r;       // residual at S0 (normalised)
    double* hit_w;       // robust weight
    double* dist;        // distance, input units (reordered by the median)
    // Per worker: a batch of closest-point queries (kPassBatch: closest_pass.h), and the worker's
    // status.
    double* batch_q;
    uint32_t* batch_hint;
    uint32_t* batch_slot;
    dffd_closest_hit* batch_hit;
    dffd_status* worker_status;

    // The cameras, acting on normalised coordinates (12 each), and their pixels per normalised
    // unit at the model's centre.
    double* cam;
    double* cam_scale;

    // A run with a triangle mask: the closest-point hierarchy holds only the allowed triangles,
    // compacted (mask_tri, 3 each); mask_model maps a compacted triangle to the model's, and
    // mask_compact a model triangle to its compacted one (kNone where masked out).
    uint32_t* mask_tri;
    uint32_t* mask_model;
    uint32_t* mask_compact;
    double* weight_sums;  // one per 1024 attractors: the weights' partial sums (set_weights)
};

namespace dffd {
namespace fit {

constexpr uint32_t kNone = 0xffffffffu;
constexpr uint32_t kMaxWorkers = 256;
// From this many controls on, the factorisation is reordered (order_controls) and the passes
// over the matrices go to the workers (assemble.cpp).
constexpr uint32_t kEnvelopeMin = 128;

// One run (or linearisation): the problem's sizes and data, and the caller's workers.
struct FitRun {
    dffd_fit_work* w;
    const dffd_binding* b;
    uint32_t m;  // control-mesh vertices (state: 3 m)
    uint32_t n3;
    const double* points;
    uint32_t n_points;  // the attractors attached: f->order's first n_points (isolated ones dropped)
    uint32_t n_given;   // the attractors given
    double isolated_factor;  // the options' (drop_isolated)
    uint32_t isolated_k;
    const dffd_obs2d* obs2d;
    uint32_t n_obs2d;
    double c2;      // weight of the 2D term (the options' weight2d)
    double lambda;  // this outer iteration's (the options', or the schedule's)
    // The attractors' optional per-point weights and normals (NULL: none), indexed by attractor.
    const double* point_weights;
    const double* point_normals;
    double cos_max;       // cosine of the options' normal_max_angle
    uint32_t kernel;      // dffd_fit_kernel
    double mad_factor;    // the ROBUST kernel's multiple of sigma
    double floor_factor;  // the ROBUST kernel's multiple of d0 in its floor
    double scale_floor;   // the ROBUST kernel's floor: the first iteration's median distance / L
    // The triangles the attractors attach to: the model's, or the mask's compacted ones.
    const uint32_t* attach_tri;
    uint32_t n_attach_tri;
    bool masked;
    const dffd_fit_landmark* landmarks;
    uint32_t n_landmarks;
    double landmark_w;    // the options' landmark_weight
    uint32_t folds;       // the options' fold_guard (dffd_fit_folds)
    const double* fold_rest;  // the rest pose folds are judged against (the options', or the binding's)
    double E0;      // sum w r0^2 at the linearisation point
    Workers workers;  // the caller's, at most w->workers
    uint32_t n_edge_hits;  // assembly: attractors on an edge or a vertex (in w->edge_hits)
};

// isolated.cpp. Drops the isolated attractors from the first n entries of f->order, keeping
// their order: those with fewer than k others within factor times the median distance to the
// k-th nearest (over a sample; see dffd_fit_options.isolated_factor). Returns how many are
// kept: n when factor is 0, k is 0 or above 32, n <= 4 k, or the median is 0 (duplicates). Uses
// sort_tmp, hit_tri, hit_face, hit_r and dist as scratch, and leaves hit_tri kNone (no hints).
uint32_t drop_isolated(dffd_fit_work* f, const double* points, uint32_t n, double factor, uint32_t k);

// Entry (R, C), fenv[R] <= C <= R, of a matrix stored as H and factor are.
inline size_t at(const dffd_fit_work* f, uint32_t R, uint32_t C) {
    return (size_t)f->row_off[R] + (C - f->fenv[R]);
}

// Row r of the controls' order in the factorisation's.
inline uint32_t spos(const dffd_fit_work* f, uint32_t r) { return 3 * f->pos[r / 3] + r % 3; }

// The model of binding b deformed by the state S (normalised displacements of the mesh controls;
// the corners fixed), in input units, with the normalisation of f's last run or linearisation.
inline void deform(const dffd_fit_work* f, const dffd_binding* b, const double* S, double* out) {
    deform_rows(b, S, f->m, f->L, out);
}

// fit.cpp. The attachments of data's 3D attractors (its other kinds are ignored) to the model
// deformed by the state S (NULL: the rest pose), with their weights: what an outer iteration of a
// run starts from (dffd_fit_linearise is this and the assembly). pr (may be NULL) receives the run,
// median and rms (may be NULL) the distances' (input units).
dffd_status attach_at(dffd_fit* fit, const dffd_binding* b, const dffd_fit_data* data, const double* state,
                      const dffd_fit_options* options, FitRun* pr, double* median, double* rms);

// attach.cpp. The attractors in Morton order (w->order), every hint cleared.
void start_attachments(dffd_fit_work* f, const double* points, uint32_t n);
// Attaches every attractor to its closest facet of w->verts (the first pass builds the
// hierarchy, later ones refit it): the hit_* arrays and dist.
dffd_status attach(FitRun& pr, bool refit);
// Whether the last attachment pass left a hierarchy of as many facets, over as many vertices, for
// as many attractors as pr has: then it can be refit and its order and triangles kept as hints
// (the answers do not depend on the tree, the order or the hints; only the speed does).
bool warm_usable(const FitRun& pr);
// Median and RMS of w->dist (reordering it).
void distance_figures(dffd_fit_work* f, uint32_t n, double* median, double* rms);
// hit_w from hit_r by the run's kernel (median: of the distances, input units; the first
// iteration's also sets the ROBUST kernel's floor), times the per-point weights, zero where an
// attractor's normal disagrees with its facet's. Returns the mean weight.
double set_weights(FitRun& pr, double median, bool first);
// Model triangles of w->verts whose normal turned by more than 90 degrees from the rest pose
// pr.fold_rest (or whose area vanished while the rest had some); with mark, also flags them in
// w->folded (1: turned over, 0: not).
uint32_t inverted_triangles(const FitRun& pr, bool mark = false);
// Model triangles of w->verts turned over that w->folded does not flag (new folds); with
// mark_hot, w->ctrl_hot is 1 for the controls in their corners' rows and 0 elsewhere.
uint32_t new_folds(const FitRun& pr, bool mark_hot = false);
// The final figures of the attractors' distances (w->dist, reordered): mean, 90th and 95th
// percentiles (lower), largest.
void final_distances(dffd_fit_work* f, uint32_t n, double* mean, double* p90, double* p95, double* max);

// assemble.cpp. The union of the Sibson rows of a triangle's three vertices over the mesh
// controls: the controls into idx (increasing), each vertex's weight into U[3 s + v]; the count.
uint32_t facet_union(const dffd_binding* b, uint32_t m, const uint32_t* tri, uint32_t* idx, double* U);
// H, rhs and E0 from the attachments.
void assemble(FitRun& pr);
// The 2D observations at S: their cost; when Hout is given, their Gauss-Newton matrix added into
// the lower envelope of the factorisation's matrix; when gout is given, their gradient added.
double obs2d_terms(const FitRun& pr, const double* S, double* Hout, double* gout);
// The landmark pairs at S: their cost; their matrix added into the factorisation's matrix when
// Hout is given, their gradient when gout is.
double landmark_terms(const FitRun& pr, const double* S, double* Hout, double* gout);
// The landmarks' RMS distance to their targets at S (input units).
double landmark_rms(const FitRun& pr, const double* S);
// The cost at S of the problem linearised at S0: 3D terms, stiffness, 2D terms, landmarks.
double cost_at(const FitRun& pr, const double* S0, const double* S);
// g = H (S - S0) - rhs: the 3D terms' gradient.
void gradient_3d(const FitRun& pr, const double* S0, const double* S, double* g);
// factor = H (the lower envelope), by rows.
void copy_normal_matrix(const FitRun& pr);

// stiffness.cpp. K of the control triangles at rest (w->k_*; none: K = 0).
dffd_status sparse_stiffness(dffd_fit_work* f, const double* xyz, uint32_t m, const uint32_t* tri, uint32_t nt,
                             uint32_t* n_degenerate, uint32_t* first_degenerate);
// w->k_val again, each control triangle's terms times scale[t] (NULL: K at rest; the pattern unchanged).
void scaled_stiffness(dffd_fit_work* f, const double* xyz, uint32_t m, const uint32_t* tri, uint32_t nt,
                      const double* scale);
// lambda / 2 sum over the axes of S^T K S; its gradient added to gout when given.
double regulariser(const FitRun& pr, const double* S, double* gout);
// lambda K added to the factorisation's matrix A (its lower envelope).
void add_stiffness(const FitRun& pr, double* A);

// order.cpp. The order and the storage of the normal matrices for this run: perm, pos, bfirst,
// fenv, block_off, row_off, cover_end (H and factor are its scratch: the coupling's lists and
// bits). DFFD_ERR_CAPACITY when the envelope exceeds the limits.
dffd_status order_controls(const FitRun& pr, const uint32_t* control_triangles, uint32_t n_control_triangles);
// Cholesky of the lower envelope in place (env: each row's first column, off: where it starts);
// false when the matrix is not positive definite. Panels on the workers from 128 unknowns on.
bool cholesky_env(double* A, uint32_t n, const uint32_t* env, const uint64_t* off, const Workers& workers);
// For the tests: whether cholesky_env takes its AVX kernels on this processor (x86-64 built by
// GCC, the processor and the system with AVX), and cholesky_env by the chosen kernels (the AVX
// ones only when available, else the build's own); both give the same bits.
bool cholesky_env_avx_available();
bool cholesky_env_kernel(double* A, uint32_t n, const uint32_t* env, const uint64_t* off, const Workers& workers,
                         bool avx_kernel);
// For the tests: the fit's order (perm, pos and first, m each) from the coupling's lists (start:
// m + 1, adj: cap entries) built from the bits of words / ceil(m / 64) controls at a time (bits:
// words), as order_controls does; scratch 3 m, U 3 m. False when the lists do not fit.
bool order_from_lists(const dffd_binding* b, uint32_t m, const uint32_t* control_triangles,
                      uint32_t n_control_triangles, uint64_t* bits, size_t words, uint32_t* start, uint32_t* adj,
                      size_t cap, uint32_t* scratch, double* U, uint32_t* perm, uint32_t* pos, uint32_t* first);
// Solves L L^T x = x with the factor of cholesky_env.
void cholesky_env_solve(const double* L, uint32_t n, const uint32_t* env, const uint64_t* off, double* x);

}  // namespace fit
}  // namespace dffd

#endif

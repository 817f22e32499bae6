/* dffd: the least-squares DFFD fit (Ilic & Fua, ECCV 2002, section 3; ../docs method section 4).
 *
 * State S: the displacements of the control-mesh vertices (the corners stay fixed). The model
 * follows through the frozen Sibson rows of the binding: p'_k = p_k + sum_i u_ki S_i. The fit
 * minimises, in coordinates normalised by the model's size L (the diagonal of its bounding
 * box, so that lambda means the same in any units),
 *
 *   C(S) = 1/2 sum_j w_j r_j^2                                3D attractors
 *        + weight2d * 1/2 sum_k |e_k|^2                       2D observations
 *        + landmark_weight * 1/2 sum_l v_l |p_l(S) - t_l|^2   landmark pairs
 *        + lambda / 2 * sum over x, y, z of S_axis^T K S_axis  stiffness of the control mesh
 *
 * the paper's chi^2 (Eq. 9 and 11: sums over the observations) plus its regulariser: r_j the
 * orthogonal distance of attractor j to its closest facet of the current model (normalised),
 * w_j its weight (the robust kernel's, times the caller's per-point weight, zero where the
 * attractor's normal disagrees with its facet's), p_l(S) a landmark's model point, t_l its
 * target and v_l its weight (all lengths normalised), w_j = exp(-d_j / median d) for the
 * paper's kernel, e_k the reprojection error of a model vertex in
 * its camera, converted from pixels to normalised length at the model (divided by the camera's
 * pixels per unit length at the model's centre, times L), and K the cotangent stiffness matrix
 * of the control mesh at rest (C0 linear triangle elements). Being sums, the data terms weigh
 * more against the regulariser as observations are added, as in the paper.
 *
 * Each outer iteration attaches every attractor to its closest facet (exactly, closest.h),
 * recomputes the weights, then runs Levenberg-Marquardt with the attachments, barycentric
 * coordinates, normals and weights fixed (the 3D residuals are then linear in S: point-to-plane
 * linearisation), the 2D projections remaining nonlinear:
 *
 *   (A^T W A + lambda K + mu D) dS = -A^T W F - lambda K S,   D = diag of the rest,
 *
 * accepting a step only when the cost falls. The normal equations are assembled directly from
 * the sparse Sibson rows (per facet: (U_f^T M_f U_f) kron (n n^T)), never as a dense Jacobian,
 * and factorised in place (Cholesky) in arena memory.
 *
 * Memory: fixed at init from the limits; run never allocates. The normal matrices are kept as
 * their lower envelopes in a reverse Cuthill-McKee order of the controls (from 128 controls on;
 * below, the whole lower triangle): 144 bytes per 3 x 3 block, and the factorisation costs the
 * sum over rows of (row width)^2 / 2 operations a step (see the README). The stiffness matrix is
 * kept by rows (the control mesh's edges). The binding, the freeze's workspace and the fit in one
 * buffer: dffd/problem.h.
 */
#ifndef DFFD_FIT_H
#define DFFD_FIT_H

#include <stddef.h>
#include <stdint.h>

#include "dffd/arena.h"
#include "dffd/dffd.h"
#include "dffd/parallel.h"
#include "dffd/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DFFD_FIT_MAX_ITERATIONS 64
/* The largest isolated_k of dffd_fit_options. */
#define DFFD_FIT_ISOLATED_MAX_K 32
/* The most control points a fit takes (corners included). Beyond a few thousand, size the
 * normal matrices by their envelope (max_envelope_blocks, dffd_fit_envelope_blocks): the whole
 * triangle grows as the square of the controls. */
#define DFFD_FIT_MAX_CONTROLS (1u << 20)

typedef struct dffd_fit_limits {
    uint32_t max_vertices;          /* model vertices */
    uint32_t max_triangles;         /* model triangles */
    uint32_t max_controls;          /* control points, corners included (the binding's), at most
                                     * DFFD_FIT_MAX_CONTROLS */
    uint32_t max_control_triangles; /* control-mesh triangles (regulariser) */
    uint32_t max_observations;      /* 3D attractors */
    uint32_t max_observations2d;    /* 2D observations */
    uint32_t max_cameras;
    uint32_t max_workers;           /* parallel workers the fit may be given (0 or 1: one) */
    /* 3 x 3 blocks of the normal matrix kept: its lower envelope in the factorisation's order,
     * the diagonal included (dffd_fit_envelope_blocks gives a binding's exact count). 0: all of
     * the lower triangle, m (m + 1) / 2 for m = max_controls, enough for any binding. The two
     * matrices of the fit cost 144 bytes a block. */
    uint64_t max_envelope_blocks;
    uint32_t max_landmarks;         /* landmark pairs (dffd_fit_data.landmarks) */
} dffd_fit_limits;

typedef struct dffd_obs2d {
    uint32_t vertex; /* model vertex */
    uint32_t camera; /* index into the cameras */
    double u, v;     /* pixel where the vertex is seen */
} dffd_obs2d;

/* The observations a fit is run on: sets of observations of different kinds, each an array and
 * its count (NULL and 0: none of that kind). Start from dffd_fit_data_default (every field zero;
 * in C `dffd_fit_data d = {0};` is the same) and fill in the kinds you have. Kinds that later
 * versions add come as new fields whose zero value means "none of them", so code written this way
 * keeps compiling and means the same. A fit needs at least one observation, 3D or 2D. */
/* A landmark pair: a point of the model, the barycentric combination of up to three of its
 * vertices (a vertex: vertex = {k, k, k}, bary = {1, 0, 0}; a point of triangle t: its three
 * vertices and the point's barycentric coordinates), that belongs at a target point. */
typedef struct dffd_fit_landmark {
    uint32_t vertex[3];
    double bary[3];   /* finite, summing to 1 (to 1e-9) */
    double target[3]; /* input units */
    double weight;    /* >= 0: this pair's weight (times the options' landmark_weight) */
} dffd_fit_landmark;

typedef struct dffd_fit_data {
    const double* points;      /* 3D attractors: 3 per point, input units */
    uint32_t n_points;
    const dffd_obs2d* obs2d;   /* 2D observations of model vertices */
    uint32_t n_obs2d;
    const double* cameras;     /* the cameras they refer to: 12 per camera, the 3x4 projection */
    uint32_t n_cameras;        /* matrix row-major, acting on input units */
    /* Optional, per attractor (n_points each; NULL: none): */
    const double* point_weights; /* a weight >= 0 multiplying the robust weight (0: ignored) */
    const double* point_normals; /* 3 each: the surface normal the attractor was seen with
                                    (dffd patches --normals), or zeros for none: an attachment
                                    to a facet whose normal is further than the options'
                                    normal_max_angle from it gets weight 0 */
    /* Optional, per model triangle (NULL: every triangle): nonzero where the triangle may
     * attract attractors (masks out, say, the inside of the eyes and the mouth). Attractors
     * attach to the closest allowed triangle, exactly. At least one must be allowed. */
    const uint8_t* triangle_mask;
    /* Landmark pairs, a weighted term of their own (at most the limits' max_landmarks). */
    const dffd_fit_landmark* landmarks;
    uint32_t n_landmarks;
} dffd_fit_data;

/* No observations of any kind (every field zero). */
void dffd_fit_data_default(dffd_fit_data* data);

typedef enum dffd_fit_kernel {
    DFFD_FIT_KERNEL_NONE = 0,  /* w = 1 */
    DFFD_FIT_KERNEL_EXP = 1,   /* w = exp(-d / median d) (the paper's, sign fixed): the scale
                                  follows the median down as the fit converges */
    DFFD_FIT_KERNEL_ROBUST = 2 /* w = exp(-d / s), s = max(robust_mad_factor * sigma, robust_floor * d0): sigma
                                  the residuals' robust spread (1.4826 times the median absolute
                                  deviation of the signed residuals), d0 the median distance at
                                  the run's first iteration. The scale cannot fall below the
                                  noise nor below the start's misfit, so regions not fitted yet
                                  keep pulling (see the README) */
} dffd_fit_kernel;

/* What the fit does about model triangles that a step would turn over (more than 90 degrees from
 * their rest normal, or to no area), dffd_fit_options.fold_guard. A triangle already turned over
 * when an outer iteration starts does not count in that iteration. */
typedef enum dffd_fit_folds {
    DFFD_FIT_FOLDS_ALLOW = 0,   /* nothing: the paper's unguarded steps */
    DFFD_FIT_FOLDS_HALVE = 1,   /* each LM step that would fold one is halved until it does not
                                   (at most 12 times, else not taken). The whole step shrinks, so
                                   a fold anywhere slows the fit everywhere */
    DFFD_FIT_FOLDS_STIFFEN = 2, /* after the outer iteration's solve, if the model it
                                   gives folds a triangle, the solve is redone from the same
                                   start with lambda doubled, up to 8 times (then the stiffest
                                   solution is kept): the iteration's lambda is the smallest of
                                   lambda, 2 lambda, 4 lambda, ... that folds nothing. The data
                                   keep pulling at full strength, only the regulariser grows for
                                   that iteration (the report's lambda and fold_stiffenings) */
    DFFD_FIT_FOLDS_LOCAL = 3    /* (default) as STIFFEN, but first only where the folds are: each
                                   redo doubles the stiffness of the control triangles with two
                                   or more corners in the Sibson rows of a newly folded
                                   triangle's corners, up to 6 times, while the rest of the control mesh
                                   keeps its lambda; if folds remain, lambda is then doubled as
                                   STIFFEN does, up to 8 times. The multipliers are 1 again at
                                   every outer iteration */
} dffd_fit_folds;

struct dffd_fit_iteration;
/* Called after every outer iteration (the core has no clock: a caller times them here, or gives
 * the options a clock, which fills the phase times of the report). */
typedef void (*dffd_fit_progress_fn)(void* user, uint32_t iteration, const struct dffd_fit_iteration* it);

typedef struct dffd_fit_options {
    double lambda;            /* regulariser weight (dimensionless); default 1 */
    uint32_t iterations;      /* outer iterations (attach, weight, solve, deform); default 3 */
    uint32_t max_lm_steps;    /* LM steps tried per outer iteration; default 20 */
    uint32_t kernel;          /* dffd_fit_kernel; default ROBUST (EXP: the paper's) */
    double weight2d;          /* weight of the 2D term relative to the 3D term; default 1 */
    double cost_tolerance;    /* LM stops when a step lowers the cost by at most this fraction; 1e-12 */
    double step_tolerance;    /* ... or when a step is at most this (its largest component, in
                                 normalised units; not taken); 1e-12 */
    dffd_fit_progress_fn progress; /* optional; NULL by default */
    void* progress_user;
    /* Optional workers for the closest-point passes and the assembly (NULL by default: the
     * calling thread only). Up to the limits' max_workers are used; the results are the same
     * bits with any number. */
    const dffd_parallel* parallel;
    /* Optional clock (seconds, any origin; NULL by default): with it the report's iterations
     * carry the time of each phase. Read a few times per outer iteration. */
    double (*clock)(void* user);
    void* clock_user;
    double robust_mad_factor; /* the ROBUST kernel's multiple of sigma; default 3 */
    double robust_floor;      /* the ROBUST kernel's multiple of d0 in its floor; default 1 */
    double lambda_final;      /* > 0: lambda goes geometrically from lambda at the first
                                 iteration to this at the last (a stiffness schedule); 0
                                 (default): lambda throughout */
    double landmark_weight;   /* weight of the landmark term; default 1 */
    double normal_max_angle;  /* degrees, for dffd_fit_data.point_normals; default 60 */
    int fold_guard;           /* dffd_fit_folds; default LOCAL (ALLOW: the paper's) */
    /* The rest pose that folds are judged against (3 per model vertex), or NULL (default): the
     * binding's rest. dffd_levels gives every level the model as it came, so that a later level
     * cannot turn over what an earlier one bent. */
    const double* fold_rest;
    /* Nonzero (default): after the last iteration, one more closest-point pass gives the report's
     * final figures (median_final .. max_final, landmark_rms_final, inverted_final). 0: that pass
     * is skipped (the vertices and displacements are the same; those figures are 0 and
     * final_attach_seconds 0), for a caller that does not read them: dffd_levels skips it at
     * every level but the last and takes those figures from the next level's first attachment,
     * the same model. */
    int final_figures;
    /* Nonzero: this fit object's last closest-point pass was over the same model triangles (and
     * mask) and the same attractors, as between the levels of dffd_levels (which sets it): its
     * hierarchy is refit to the model instead of built, and its attractors' order and last
     * triangles start the search. The answers are the same bits either way (they do not depend
     * on the tree, the order or the hints); when the counts of triangles, vertices or attractors
     * differ the run starts cold. 0 (default): cold. */
    int warm_start;
    /* Up to this many outer iterations more than `iterations` (default 0: none), one at a time
     * while the fit is still moving: another iteration runs when the median distance measured at
     * the start of the next one (the pass that gives the final figures) is below (1 -
     * more_min_drop) times the one before, or when the iteration before moved the model's
     * vertices by more than more_min_motion (the RMS of their movement over the model's
     * bounding-box diagonal: the report's `motion`; 0 turns this second rule off). dffd_levels
     * uses it at its last level only. A stiffness schedule (lambda_final) stays at lambda_final
     * in the added iterations. */
    uint32_t more_iterations;
    double more_min_drop;     /* default 0.1 */
    double more_min_motion;   /* default 0.004 */
    /* Isolated attractors: outliers away from every surface the data sample. An attractor whose
     * distance to its isolated_k-th nearest other attractor exceeds isolated_factor times the
     * median of that distance (over the attractors of index 0 modulo n / 1024, rounded down:
     * all of them below 2048; distances compared squared) takes no part in the fit: it is not
     * attached, and the distances, medians and weights (and the report's figures) leave it out;
     * the report's `isolated` counts them. Decided once, from the attractors alone (exactly: the
     * same attractors on every machine). 0 turns it off; also off with at most 4 isolated_k
     * attractors, or when that median is 0 (duplicates). Default 2.5, isolated_k 8 (1 .. 32). */
    double isolated_factor;
    uint32_t isolated_k;
} dffd_fit_options;

void dffd_fit_options_default(dffd_fit_options* o);

typedef enum dffd_fit_termination {
    DFFD_FIT_LM_MAX_STEPS = 0,   /* the LM used all its steps */
    DFFD_FIT_LM_COST = 1,        /* the cost stopped decreasing (relative change below tolerance) */
    DFFD_FIT_LM_STEP = 2,        /* the step became negligible */
    DFFD_FIT_LM_NO_DECREASE = 3, /* no step lowered the cost (damping reached its bound) */
    DFFD_FIT_LM_OPTIMUM = 4      /* the gradient vanished */
} dffd_fit_termination;

/* The termination's name as the fit report writes it: "max_steps", "cost", "step",
 * "no_decrease", "optimum" ("unknown" for another value). */
const char* dffd_fit_termination_str(uint32_t termination);

typedef struct dffd_fit_iteration {  /* one outer iteration */
    double median_distance; /* data-to-model distances at the attachment (input units) */
    double rms_distance;
    double cost_before;     /* C at the start of the LM */
    double cost_after;
    uint32_t lm_steps;      /* factorisations */
    uint32_t lm_accepted;
    uint32_t termination;   /* dffd_fit_termination */
    /* Phase times in seconds, from the options' clock (0 without one): the deform and the
     * closest-point pass with the distances and weights; the assembly of the normal equations;
     * the Levenberg-Marquardt steps. */
    double attach_seconds;
    double assemble_seconds;
    double solve_seconds;
    double mean_weight;        /* the attractors' mean weight (robust, per point, normals) */
    double landmark_rms;       /* RMS distance of the landmarks to their targets (input units) */
    double lambda;             /* the stiffness weight used (lambda_final: the schedule's) */
    uint32_t inverted;         /* model triangles whose normal turned by more than 90 degrees
                                  from the rest pose (or lost its area), at the attachment (the
                                  options' fold_rest, if given) */
    uint32_t fold_halvings;    /* steps halved by the fold guard in this iteration (HALVE) */
    uint32_t fold_stiffenings; /* solves redone by STIFFEN or LOCAL in this iteration (lambda
                                  doublings, and LOCAL's local doublings first) */
    double motion;             /* the model's movement in this iteration's solve: the RMS over
                                  its vertices, over the model's bounding-box diagonal (the
                                  measure of more_min_motion) */
} dffd_fit_iteration;

typedef struct dffd_fit_report {
    uint32_t iterations;
    dffd_fit_iteration it[DFFD_FIT_MAX_ITERATIONS];
    double median_final;    /* distances after the last iteration (input units) */
    double rms_final;
    double final_attach_seconds; /* the last deform and closest-point pass (options' clock) */
    double cost_final;
    double scale;           /* L, the normalisation length */
    uint32_t degenerate_control_facets; /* zero-area control facets, skipped by the regulariser */
    uint32_t first_degenerate_facet;
    /* The final model against the data: the attractors' distances to it (input units; the
     * triangles allowed by the mask), their mean, 90th and 95th percentiles and largest; the
     * landmarks' RMS distance to their targets; the inverted triangles. */
    double mean_final;
    double p90_final;
    double p95_final;
    double max_final;
    double landmark_rms_final;
    uint32_t inverted_final;
    /* The same four distance figures at the first iteration's attachment (the start), as
     * it[0]'s median and RMS; what dffd_levels reports as the final figures of the level before. */
    double mean_start;
    double p90_start;
    double p95_start;
    double max_start;
    uint32_t isolated;      /* attractors dropped as isolated (options' isolated_factor) */
} dffd_fit_report;

/* The fit's working memory (the attachments, the normal matrices, the state: src/fit/fit_internal.h),
 * carved from the arena by dffd_fit_init; the last run's normalisation length is its report's
 * scale. */
struct dffd_fit_work;

typedef struct dffd_fit {
    dffd_fit_limits limits;     /* as given to dffd_fit_init */
    struct dffd_fit_work* work; /* NULL before a successful dffd_fit_init */
    uint32_t initialised;  /* set by a successful init; a call on an object without it returns
                              DFFD_ERR_STATE */
} dffd_fit;

size_t dffd_fit_size(const dffd_fit_limits* limits);
dffd_status dffd_fit_init(dffd_fit* f, dffd_arena* arena, const dffd_fit_limits* limits);

/* Fits the binding's model (its triangles are the model's facets) to the observations in data:
 * its 3D attractors and its 2D observations, seen through its cameras. control_triangles index
 * the control-mesh vertices (0 .. b->n_mesh_controls - 1): the regulariser's mesh. On success
 * displacements (3 per control point of the binding, corners 0) and vertices (3 per model
 * vertex: the fitted model) are written, and the report. Errors: DFFD_ERR_INVALID_ARGUMENT
 * (non-finite input, index out of range, bad option, no observations at all, binding without
 * triangles), DFFD_ERR_CAPACITY (a limit), DFFD_ERR_DEGENERATE (every control facet degenerate,
 * or a camera that cannot see the model), DFFD_ERR_NUMERIC (the normal equations could not be
 * factorised even with damping), DFFD_ERR_STATE (f not initialised). */
dffd_status dffd_fit_run(dffd_fit* f, const dffd_binding* b, const uint32_t* control_triangles,
                         uint32_t n_control_triangles, const dffd_fit_data* data,
                         const dffd_fit_options* options, double* displacements, double* vertices,
                         dffd_fit_report* report);

/* Scratch bytes dffd_fit_envelope_blocks needs for n_controls control-mesh vertices. */
size_t dffd_fit_envelope_scratch(uint32_t n_controls);

/* The blocks of the normal matrix's lower envelope that fitting binding b with these control
 * triangles needs: the value of dffd_fit_limits.max_envelope_blocks that fits it exactly.
 * scratch: at least dffd_fit_envelope_scratch(b->n_mesh_controls) bytes, aligned to 8. */
dffd_status dffd_fit_envelope_blocks(const dffd_binding* b, const uint32_t* control_triangles,
                                     uint32_t n_control_triangles, void* scratch, size_t scratch_bytes,
                                     uint64_t* blocks);

/* The normal matrix H of the last run or linearisation, expanded: out is 3m x 3m, row-major, in
 * the controls' order (m = b->n_mesh_controls of that run). */
dffd_status dffd_fit_normal_matrix(const dffd_fit* f, double* out);

/* For tests and diagnostics: the linearisation at the state S (normalised displacements, 3 per
 * control-mesh vertex; NULL: the rest pose). Attaches data's 3D attractors (its other kinds are
 * ignored; the isolated ones left out, as the options say) to the model deformed by S, with
 * their weights, and assembles the 3D normal equations
 * into H (dffd_fit_normal_matrix) and their right side, scaled as in the cost; the attachments
 * and the right side are in the working memory (src/fit/fit_internal.h). */
dffd_status dffd_fit_linearise(dffd_fit* f, const dffd_binding* b, const dffd_fit_data* data,
                               const double* state, const dffd_fit_options* options);

/* The cotangent stiffness matrix of a triangle mesh (m vertices, row-major m x m, symmetric,
 * positive semi-definite, zero on constants): K = sum over triangles of the C0 linear element
 * matrices; zero-area triangles (below 1e-12 of the mean area) are skipped and counted. */
dffd_status dffd_stiffness(const double* xyz, uint32_t m, const uint32_t* triangles, uint32_t nt,
                           double* K, uint32_t* n_degenerate, uint32_t* first_degenerate);

#ifdef __cplusplus
}
#endif

#endif

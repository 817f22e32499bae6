/* dffd: initial alignment of the generic model to the data (method.md section 4, "Initialisation").
 *
 * Before the fit, the generic model is brought close to the data by a similarity x' = s R x + t
 * (R a proper rotation, s > 0; s = 1 for a rigid transform). Three ways to get it:
 *
 *  - 3D landmark pairs (model point <-> target point): the weighted least-squares similarity in
 *    closed form. Horn, "Closed-form solution of absolute orientation using unit quaternions",
 *    JOSA A 4(4), 1987: the rotation is the unit quaternion of the largest eigenvalue of the 4x4
 *    matrix N built from the cross-covariance (his section 4); the scale is the asymmetric
 *    least-squares one of Umeyama, "Least-squares estimation of transformation parameters
 *    between two point patterns", PAMI 13(4), 1991 (eq. 42: the error is measured in the target's
 *    frame), and the translation maps the weighted centroids onto each other.
 *
 *  - 2D picks, the paper's way (Ilic & Fua 2002, section 4.1: five hand-picked image points, the
 *    outer eye corners, the mouth corners and the nose tip, with a known camera): the similarity
 *    minimising the squared reprojection error of model points seen at pixels through 3x4
 *    projection matrices, by Levenberg-Marquardt over 6 (7 with scale) parameters, the rotation
 *    updated by a local axis-angle vector. Its starts: (0) the caller's pose, (1) that pose
 *    refined by the object-space iteration of Lu, Hager & Mjolsness (PAMI 22(6), 2000: move every
 *    transformed point onto its line of sight, re-solve the absolute orientation), (2, 3) the
 *    closed forms from the picks back-projected at each camera's depth of the start's centroid
 *    and at the depth where the picks spread like the model points, each refined the same way,
 *    and (4) the mirror of the best result (near-planar picks seen from afar have a second,
 *    depth-reversed minimum). The lowest-cost converged pose with every pick in front of its
 *    camera wins.
 *
 *  - No landmarks: a robust ICP (Besl & McKay, "A method for registration of 3-D shapes", PAMI
 *    14(2), 1992) of the model (a triangle mesh) to a point cloud. The model stays fixed: the
 *    data are mapped by the inverse transform and matched to their exact closest points on the
 *    model (closest.h, built once per run), each pair weighted by w = exp(-d / median d) (the
 *    fit's kernel, method.md section 4) and cut off beyond `trim` medians; the update is the
 *    weighted closed form above, accelerated as in Besl & McKay's section IV.C (a jump along the
 *    registration path when its last steps line up, undone if the objective rises). Starts:
 *    the caller's pose, its rotation with the centroids (and spreads) matched, and the
 *    principal axes of the model's surface and of the data paired with the 4 sign choices of a
 *    proper rotation (or all 24 axis orders); each runs a few iterations on a subsample, the
 *    lowest median distance goes on.
 *
 * Rigid fits (with_scale = 0) keep the scale of the caller's start (1 without a start).
 *
 * Memory: the closed forms and the picks need none. The ICP carves, at init, its working struct
 * (about 350 bytes), the closest-point structure for the model, 56 bytes per data point and about
 * 6 KB of query batch per worker; run never allocates.
 * Determinism: no randomness; the same inputs give the same bits.
 */
#ifndef DFFD_ALIGN_H
#define DFFD_ALIGN_H

#include <stddef.h>
#include <stdint.h>

#include "dffd/arena.h"
#include "dffd/closest.h"
#include "dffd/parallel.h"
#include "dffd/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------------------------------------------
 * The similarity x' = scale * R x + t. */
typedef struct dffd_similarity {
    double scale;          /* s > 0 (1 for a rigid transform) */
    double rotation[9];    /* R, row-major, orthonormal with det +1 */
    double translation[3]; /* t */
} dffd_similarity;

void dffd_similarity_identity(dffd_similarity* T);
/* out = s R p + t; out may be p. */
void dffd_similarity_apply(const dffd_similarity* T, const double p[3], double out[3]);
/* The same for n points (xyz interleaved); out may be xyz. */
void dffd_similarity_apply_points(const dffd_similarity* T, const double* xyz, uint32_t n, double* out);
/* The 4x4 homogeneous matrix, row-major: [s R | t ; 0 0 0 1]. */
void dffd_similarity_to_matrix(const dffd_similarity* T, double m[16]);
/* Reads a 4x4 row-major matrix back: the last row must be (0 0 0 1) and the upper 3x3 a positive
 * multiple of a rotation (to 1e-9 relative), else DFFD_ERR_INVALID_ARGUMENT. The rotation is
 * re-orthonormalised. */
dffd_status dffd_similarity_from_matrix(const double m[16], dffd_similarity* T);
/* x -> T^-1 x: scale 1/s, rotation R^T, translation -R^T t / s. */
void dffd_similarity_inverse(const dffd_similarity* T, dffd_similarity* inv);
/* out = a o b (x -> a(b(x))); out may be a or b. */
void dffd_similarity_compose(const dffd_similarity* a, const dffd_similarity* b, dffd_similarity* out);
/* DFFD_OK if every value is finite, s > 0 and R is a rotation to 1e-9; else INVALID_ARGUMENT. */
dffd_status dffd_similarity_check(const dffd_similarity* T);

/* ---------------------------------------------------------------------------------------------
 * What a solver did. */
typedef enum dffd_align_termination {
    DFFD_ALIGN_CLOSED_FORM = 0,        /* closed form: no iterations */
    DFFD_ALIGN_CONVERGED_GRADIENT = 1, /* LM: scaled gradient (or the residual itself) vanished */
    DFFD_ALIGN_CONVERGED_STEP = 2,     /* LM: step below step_tolerance; ICP: motion below tolerance */
    DFFD_ALIGN_CONVERGED_COST = 3,     /* LM: relative cost decrease below cost_tolerance, or no
                                          step lowers the cost any more */
    DFFD_ALIGN_MAX_ITERATIONS = 4,     /* iteration limit reached first */
    DFFD_ALIGN_FAILED = 5              /* nothing usable (see the status) */
} dffd_align_termination;

typedef struct dffd_align_report {
    uint32_t pairs;       /* pairs / picks used; ICP: data points with nonzero weight at the end */
    uint32_t iterations;  /* LM iterations of the winning start; ICP: iterations in all */
    uint32_t termination; /* dffd_align_termination of the winning start */
    uint32_t starts;      /* starts tried */
    uint32_t best_start;  /* index of the winning start (0: the caller's pose) */
    double rms_before;    /* at the caller's start pose (identity if none): landmarks: weighted rms
                             |T x - y|; picks: rms reprojection error sqrt(sum_i |r_i|^2 / n) in
                             pixels (0 if a pick is behind its camera); ICP: rms data-to-model
                             distance over all points */
    double rms_after;     /* the same at the result */
    double median_after;  /* ICP: median data-to-model distance at the result; else 0 */
    double cost;          /* the final objective: landmarks: sum w |T x - y|^2; picks: 1/2 sum |r|^2;
                             ICP: sum w d^2 (weighted pairs only) */
    double condition;     /* picks: condition number of the Jacobi-scaled Gauss-Newton matrix at
                             the result (large: the pose is poorly determined); else 0 */
} dffd_align_report;

/* ---------------------------------------------------------------------------------------------
 * 3D landmark pairs. */

/* Below this ratio of the second to the largest eigenvalue of a point set's scatter matrix the
 * set counts as collinear (its thickness is below 1e-6 of its length). */
#define DFFD_ALIGN_COLLINEAR_RATIO 1e-12

/* The similarity (with_scale != 0) or rigid transform (with_scale = 0) minimising
 * sum_i w_i |s R model_i + t - target_i|^2. model and target: 3 n values; weights: n values
 * >= 0, or NULL for all 1 (pairs with weight 0 are ignored). report may be NULL. Errors:
 *   DFFD_ERR_INVALID_ARGUMENT  NULL arrays, a non-finite coordinate or weight, a negative weight;
 *   DFFD_ERR_DEGENERATE        fewer than 3 pairs of positive weight, the model points or the
 *                              target points collinear or coincident (the rotation is not
 *                              determined), or the best rotation not unique.
 * On error *out is the identity. */
dffd_status dffd_align_landmarks(const double* model, const double* target, const double* weights,
                                 uint32_t n, int with_scale, dffd_similarity* out,
                                 dffd_align_report* report);

/* ---------------------------------------------------------------------------------------------
 * 2D picks: model point i is seen at pixel (u_i, v_i) in camera c_i, whose 3x4 projection
 * matrix P (row-major, 12 values) maps (X, 1) to (u w, v w, w); w > 0 in front of the camera
 * once P is scaled so that det of its left 3x3 is positive (any nonzero multiple of P may be
 * given). Residual r_i = (P_0.X~/P_2.X~ - u_i, P_1.X~/P_2.X~ - v_i), X~ = (s R x_i + t, 1). */
typedef struct dffd_pick_options {
    int with_scale;            /* nonzero: also solve for the scale (7 parameters); default 0.
                                  Needs picks in two cameras or more with distinct centres: one
                                  camera sees a scene and its copy scaled about the camera's
                                  centre alike */
    uint32_t max_iterations;   /* LM iterations per start; default 100 */
    uint32_t object_iterations; /* object-space iterations refining each closed-form start; 30 */
    double gradient_tolerance; /* stop when every Jacobian column is orthogonal to the residual
                                  vector to this cosine, |J_k.r| <= tol |J_k| |r|, or the rms
                                  residual is below 1e-10 pixels; default 1e-10 */
    double step_tolerance;     /* stop when the step is below this (radians, log-scale, and
                                  relative to the model's size for translations); default 1e-12 */
    double cost_tolerance;     /* stop when an accepted step lowers the cost by less than this
                                  fraction; default 1e-14 */
} dffd_pick_options;

void dffd_pick_options_default(dffd_pick_options* o);

/* Fits the pose. model: 3 n values (the model's landmark points); pixels: 2 n values; cameras_of:
 * n camera indices (NULL: all picks in camera 0); cameras: 12 n_cameras values. start: the
 * caller's guess (NULL: the identity); it is one of the starts, not required to be good. Errors:
 *   DFFD_ERR_INVALID_ARGUMENT  NULL arrays, non-finite values, a camera index >= n_cameras, a
 *                              camera whose left 3x3 is singular, bad options, a bad start;
 *   DFFD_ERR_DEGENERATE        fewer than 4 picks, model points collinear, with_scale with all
 *                              picks in one camera, or the pose is not
 *                              determined by the picks (Gauss-Newton matrix singular at the
 *                              solution: condition above 1e12);
 *   DFFD_ERR_NUMERIC           no start converged within max_iterations with every pick in front
 *                              of its camera; *out is then the best pose found (if any was).
 * On other errors *out is the identity. report may be NULL. */
dffd_status dffd_align_picks(const double* model, const double* pixels, const uint32_t* cameras_of,
                             uint32_t n, const double* cameras, uint32_t n_cameras,
                             const dffd_pick_options* options, const dffd_similarity* start,
                             dffd_similarity* out, dffd_align_report* report);

/* ---------------------------------------------------------------------------------------------
 * ICP of the model (a triangle mesh) to a point cloud. */
typedef struct dffd_icp_limits {
    uint32_t max_points;    /* data points */
    uint32_t max_vertices;  /* model vertices */
    uint32_t max_triangles; /* model triangles */
    uint32_t max_workers;   /* parallel workers ICP may be given (0 or 1: one) */
} dffd_icp_limits;

typedef struct dffd_icp_options {
    int with_scale;            /* nonzero (default): similarity; 0: rigid */
    int centroid_start;        /* nonzero (default): also start from the caller's rotation with
                                  the model's surface centroid on the data's centroid (and, with
                                  scale, their rms spreads matched) */
    uint32_t axis_starts;      /* principal-axes starts: 0, 4 (default: the sign choices of a
                                  proper rotation) or 24 (all axis orders) */
    uint32_t start_iterations; /* ICP iterations run from every start before choosing; default 8 */
    uint32_t start_points;     /* at most this many data points (every k-th) while choosing; 1000 */
    uint32_t max_iterations;   /* iterations of the winner, those above included; default 100 */
    double tolerance;          /* stop when an update moves no corner of the model's bounding box
                                  by more than tolerance * (its diagonal) * s; default 1e-5 */
    double trim;               /* pairs with d > trim * median(d) get weight 0 (0: none); default 4 */
    const dffd_parallel* parallel; /* optional workers for the closest-point queries (NULL by
                                      default); the same bits with any number */
} dffd_icp_options;

void dffd_icp_options_default(dffd_icp_options* o);

/* ICP's working memory (the model's closest-point structure, the matches, the query batches:
 * src/align_icp.cpp), carved from the arena by dffd_icp_init. */
struct dffd_icp_work;

typedef struct dffd_icp {
    dffd_icp_limits limits;     /* as given to dffd_icp_init */
    struct dffd_icp_work* work; /* NULL before a successful dffd_icp_init */
    uint32_t initialised;       /* set by a successful init; a call on an object without it
                                   returns DFFD_ERR_STATE */
} dffd_icp;

/* Exact arena bytes dffd_icp_init carves (buffer aligned to DFFD_ARENA_ALIGN); 0 if the limits
 * are invalid (a zero limit, or more than 2^28 points). */
size_t dffd_icp_size(const dffd_icp_limits* limits);
dffd_status dffd_icp_init(dffd_icp* icp, dffd_arena* arena, const dffd_icp_limits* limits);

/* Aligns the model (vertices, triangles) to the n data points: out maps the model onto the data.
 * start: the caller's guess (NULL: the identity), always one of the starts. Stops when the
 * motion is below tolerance (termination CONVERGED_STEP) or after max_iterations (termination
 * MAX_ITERATIONS; the status is still DFFD_OK: ICP converges linearly and the pose is usable).
 * Errors:
 *   DFFD_ERR_STATE             icp not initialised;
 *   DFFD_ERR_INVALID_ARGUMENT  NULL arrays, non-finite values, a bad index, bad options or start;
 *   DFFD_ERR_CAPACITY          more points, vertices or triangles than the limits;
 *   DFFD_ERR_DEGENERATE        fewer than 3 data points, data or model surface collinear, or
 *                              too few pairs kept to determine the update;
 *   DFFD_ERR_NUMERIC           a non-finite update.
 * On error *out is the identity. report may be NULL. */
dffd_status dffd_icp_run(dffd_icp* icp, const double* model, uint32_t n_vertices,
                         const uint32_t* triangles, uint32_t n_triangles, const double* points,
                         uint32_t n, const dffd_icp_options* options, const dffd_similarity* start,
                         dffd_similarity* out, dffd_align_report* report);

#ifdef __cplusplus
}
#endif

#endif

/* dffd: a raw, noisy point cloud (a stereo rig's millions of points, gross mismatches among
 * them) reduced to attractors for the fit, as Ilic & Fua do (section 3.2): the cloud is cut by a
 * voxel grid, a plane is fitted robustly to the points of each cell, and each cell that holds a
 * surface gives one attractor: the inliers' centroid on their plane, with the plane's normal.
 *
 * Per cell: a least-median-of-squares start (the best of a fixed set of planes through three of
 * its points, by the median distance: the fit survives up to half the points being outliers),
 * then iteratively reweighted least squares with Tukey's biweight on the distances (the scale
 * from their median absolute deviation). Inliers are the points within `inlier_sigmas` robust
 * standard deviations. A cell is rejected with fewer than min_points points, with fewer inliers
 * than min_points or than min_inlier_fraction of its points (no dominant plane), with inliers that do not span a plane
 * (collinear), when the inliers' RMS distance to the plane exceeds max_rms times the cell size,
 * or when they are not thin across the plane against their spread along it (max_flatness): no
 * flat piece of surface, as in a cell of scattered outliers or at a sharp fold.
 *
 * Deterministic: cells are visited in the order of their grid keys, the start planes come from
 * a fixed sequence per cell, and the output is the same bits on every target. Memory: carved at
 * init from the limits (48 bytes per point and 64 per patch); run never allocates.
 */
#ifndef DFFD_PATCHES_H
#define DFFD_PATCHES_H

#include <stddef.h>
#include <stdint.h>

#include "dffd/arena.h"
#include "dffd/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct dffd_patches_limits {
    uint32_t max_points;  /* points of the raw cloud (1 .. 2^28) */
    uint32_t max_patches; /* patches kept at most (1 .. max_points) */
} dffd_patches_limits;

typedef struct dffd_patches_options {
    double cell;                /* voxel edge, input units; > 0 (required: no default) */
    uint32_t min_points;        /* points (and inliers) a cell needs; default 16, at least 3:
                                   choose the cell so that the surface's hold twice as many */
    double min_inlier_fraction; /* of the cell's points; default 0.5, in (0, 1] */
    double inlier_sigmas;       /* inlier cut, robust standard deviations; default 3 */
    double max_rms;             /* inliers' RMS distance to the plane / cell; default 0.2 */
    double max_flatness;        /* inliers' RMS across the plane / their RMS spread along its
                                   narrower direction; default 0.5 */
    uint32_t start_planes;      /* LMedS candidates per cell; default 32 */
    uint32_t iterations;        /* reweighting rounds; default 10 */
} dffd_patches_options;

void dffd_patches_options_default(dffd_patches_options* o);

typedef struct dffd_patch {
    double centre[3]; /* the inliers' centroid (on their plane), input units */
    double normal[3]; /* unit; oriented away from the cloud's centroid */
    double rms;       /* inliers' RMS distance to the plane */
    uint32_t points;  /* points in the cell */
    uint32_t inliers; /* of them, the plane's inliers */
} dffd_patch;

typedef struct dffd_patches_stats {
    uint32_t points;          /* points given */
    uint32_t cells;           /* non-empty cells */
    uint32_t kept;            /* patches written */
    uint32_t rejected_few;    /* cells with fewer than min_points points */
    uint32_t rejected_plane;  /* no dominant plane: too few inliers, or collinear inliers */
    uint32_t rejected_rms;    /* inliers too far from their plane */
    uint32_t inliers;         /* inliers of the kept patches */
} dffd_patches_stats;

/* A caller reads out, n_out and stats after a run and changes nothing; the other arrays are the
 * run's scratch. */
typedef struct dffd_patches {
    dffd_patches_limits limits; /* as given to dffd_patches_init */
    uint64_t* key;        /* per point: its cell's grid key, then sorted with the points */
    uint32_t* order;      /* per point: the points sorted by cell */
    double* dist;         /* per point of a cell: its distance to the plane (scratch) */
    double* sel;          /* per point of a cell: selection scratch for the medians */
    dffd_patch* out;      /* max_patches: the last run's patches */
    uint32_t n_out;       /* patches of the last run (0 after a refused one) */
    dffd_patches_stats stats; /* of the last run */
    uint32_t initialised;  /* set by a successful init; a call on an object without it returns
                              DFFD_ERR_STATE */
} dffd_patches;

/* Exact arena bytes dffd_patches_init carves (buffer aligned to DFFD_ARENA_ALIGN); 0 if the limits
 * are invalid. */
size_t dffd_patches_size(const dffd_patches_limits* limits);
dffd_status dffd_patches_init(dffd_patches* p, dffd_arena* arena, const dffd_patches_limits* limits);

/* Reduces the n points (3 each) to patches: p->out[0 .. p->n_out - 1], in the order of their cells,
 * and p->stats. Errors: DFFD_ERR_STATE (not initialised), DFFD_ERR_INVALID_ARGUMENT (NULL, a
 * non-finite coordinate, bad options), DFFD_ERR_CAPACITY (more points than the limits, more
 * patches than max_patches, or more than 2^21 cells along an axis: a cell far too small for the
 * cloud's extent). */
dffd_status dffd_patches_run(dffd_patches* p, const double* xyz, uint32_t n, const dffd_patches_options* options);

#ifdef __cplusplus
}
#endif

#endif

/* dffd: exact closest point on a triangle mesh.
 *
 * A 4-wide bounding-volume hierarchy over the triangles (axis-aligned boxes, Morton-order
 * midpoint splits, one triangle per leaf slot), rebuilt in place whenever the
 * vertices move (the fit does so every outer iteration), and a branch-and-bound nearest query
 * with an explicit fixed-size stack (no recursion). The answer is exact in the sense that
 * matters to the fit: the same squared distance, bit for bit, as a brute-force scan of every
 * triangle with dffd_closest_point_triangle, ties broken by the lower triangle index. It does not
 * depend on the hint, the tree or the order of the search.
 *
 * Why pruning is safe (src/closest/query.cpp has the details): the point-triangle routine clamps the
 * point it returns into the triangle's axis-aligned box and computes dist2 from that point as
 * ((dx*dx + dy*dy) + dz*dz); the box distance is computed with the same operations in the same
 * order from the per-axis gaps, each of which is at most the corresponding |dx|. IEEE rounding is
 * monotone, so the computed box distance never exceeds the computed distance of any triangle in
 * the box, and a subtree is skipped only when its box distance is strictly above the best
 * squared distance found so far.
 *
 * A cheaper bound goes before each point-triangle evaluation: the distance to the triangle's
 * plane, less a rounding margin proven in src/closest/query.cpp, squared and shrunk; a triangle is
 * skipped only when it is strictly above the best (its computed dist2 then is too).
 *
 * Batches walk the tree as packets: a run of consecutive, nearby points (the fit sorts its points
 * in Morton order) visits each node once for all of its points still active there, each point
 * keeping its own bound and its own exact pruning; whole subtrees are dropped for the packet when
 * the box of its points is farther from them than every point's bound. Scattered points search
 * one by one. The answers are the same either way.
 *
 * Memory: carved at init from the arena, sized by the limits (252 bytes per triangle + 48);
 * build and query never allocate. A batch query uses about 8 KB of stack (a packet's per-point
 * state), a single query under 1 KB. Queries only read the structure: many threads may query one
 * built structure at once.
 */
#ifndef DFFD_CLOSEST_H
#define DFFD_CLOSEST_H

#include <stddef.h>
#include <stdint.h>

#include "dffd/arena.h"
#include "dffd/parallel.h"
#include "dffd/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DFFD_CLOSEST_NONE 0xFFFFFFFFu     /* "no hint" (and the triangle of an empty answer) */
#define DFFD_CLOSEST_MAX_COORD 1e64       /* larger coordinates are rejected: squared distances
                                             and products of dot products stay finite */
#define DFFD_CLOSEST_LEAF_BIT 0x80000000u /* in a node's child: a triangle (its leaf position) */

typedef struct dffd_closest_limits {
    uint32_t max_vertices;  /* at most 2^31 - 1 */
    uint32_t max_triangles; /* at least 1, at most 2^31 - 1 */
} dffd_closest_limits;

/* Where on the triangle the closest point lies (read from the zeros of bary). */
typedef enum dffd_closest_feature {
    DFFD_CLOSEST_FACE = 0,   /* strictly inside the triangle (no zero in bary) */
    DFFD_CLOSEST_EDGE = 1,   /* on an edge (bary has one zero) */
    DFFD_CLOSEST_VERTEX = 2  /* at a vertex (bary has two zeros) */
} dffd_closest_feature;

typedef struct dffd_closest_hit {
    uint32_t triangle;  /* index of the closest triangle (DFFD_CLOSEST_NONE from the
                           point-triangle routine, which knows no mesh) */
    uint32_t feature;   /* dffd_closest_feature */
    double bary[3];     /* barycentric coordinates of the closest point (>= 0, sum 1 up to
                           rounding), in the order of the triangle's vertices */
    double point[3];    /* the closest point (inside the triangle's axis-aligned box) */
    double dist2;       /* its squared distance to the query: ((dx*dx + dy*dy) + dz*dz) */
} dffd_closest_hit;

/* Work counters, accumulated over queries (the caller zeroes them). */
typedef struct dffd_closest_stats {
    uint64_t queries;          /* points queried */
    uint64_t nodes_visited;    /* nodes whose four child boxes were tested (per point; batches:
                                  see dffd_closest_query_batch) */
    uint64_t triangles_tested; /* point-triangle evaluations, the hint's included (not those the
                                  plane bound skipped) */
} dffd_closest_stats;

/* One node of the hierarchy: the boxes of its (up to) four children, one axis at a time so that
 * the four box distances are computed together, rounded outward to float. 128 bytes. */
typedef struct dffd_closest_node {
    float lo[3][4];     /* lo[axis][slot]: the child boxes' lower corners */
    float hi[3][4];     /* their upper corners */
    uint32_t child[4];  /* node index, or DFFD_CLOSEST_LEAF_BIT | leaf position of a triangle */
    uint32_t count;     /* children in use (1..4, slots 0..count-1) */
    uint32_t leaf_mask; /* bit k set: child k is a triangle */
    uint32_t first;     /* the node's triangles are leaf positions [first, first + n_tris) */
    uint32_t n_tris;    /* triangles below the node */
} dffd_closest_node;

typedef struct dffd_closest {
    dffd_closest_limits limits; /* as given to dffd_closest_init */
    /* the implementation's arrays (see src/closest/build.cpp); read-only for callers */
    dffd_closest_node* nodes; /* n_nodes, the root at 0, breadth-first order, 64-byte aligned */
    double* tri_cache;        /* per leaf position: the triangle's three vertices (9 doubles) */
    double* tri_plane;        /* per leaf position: unit normal and 2^-10 of the largest
                                 |coordinate| (4 doubles; zeros for a flat triangle): the
                                 query's plane lower bound */
    uint32_t* order;          /* leaf position -> triangle index */
    uint32_t* leaf_of;        /* triangle index -> leaf position */
    uint32_t* scratch;        /* the build's working arrays (12 bytes per triangle); after a
                                 build its first n_triangles words are the leaf positions'
                                 Morton codes, which give unhinted queries their first bound */
    double morton_origin[3];  /* the Morton grid: cell = (2 x - origin) * scale, 1024 a side */
    double morton_scale;      /* cells per unit of 2 x - origin */
    uint32_t n_nodes;         /* nodes of the last build */
    uint32_t n_triangles;     /* triangles of the last build */
    uint32_t max_depth;       /* deepest node (root 0); at most 30 by construction */
    uint32_t level_start[32]; /* nodes of depth d: [level_start[d], level_start[d + 1]) */
    int built;                /* nonzero after a successful build (a failed one clears it) */
    uint32_t initialised;  /* set by a successful init; a call on an object without it returns
                              DFFD_ERR_STATE */
} dffd_closest;

/* Bytes dffd_closest_init carves for these limits (0 for invalid limits). */
size_t dffd_closest_size(const dffd_closest_limits* limits);
dffd_status dffd_closest_init(dffd_closest* c, dffd_arena* arena, const dffd_closest_limits* limits);

/* (Re)builds the hierarchy for these positions (the vertices are copied: xyz may change
 * afterwards). DFFD_ERR_INVALID_ARGUMENT for a NULL array, no triangles, a non-finite coordinate
 * or one beyond DFFD_CLOSEST_MAX_COORD, or an index out of range; DFFD_ERR_CAPACITY beyond the
 * limits; DFFD_ERR_STATE before init. Zero-area triangles are allowed (their closest points
 * degenerate to a segment or a point). On failure the structure is left unbuilt. */
dffd_status dffd_closest_build(dffd_closest* c, const double* xyz, uint32_t n_vertices,
                               const uint32_t* triangles, uint32_t n_triangles);

/* The same triangles, their vertices moved (a deformed model): keeps the hierarchy's topology
 * and leaf order and recomputes its boxes, several times faster than a build. The answers stay
 * exact (the same as brute force) however far the vertices move; only the pruning may weaken
 * when they move far. Errors as build; DFFD_ERR_STATE when not built, DFFD_ERR_INVALID_ARGUMENT
 * when n_triangles differs from the build's. On an error the structure is unchanged. */
dffd_status dffd_closest_refit(dffd_closest* c, const double* xyz, uint32_t n_vertices,
                               const uint32_t* triangles, uint32_t n_triangles);

/* The same as build and refit, with the per-triangle work and the boxes (level by level, from
 * the deepest) on up to max_workers of the caller's workers (par may be NULL: the calling
 * thread only). The same structure, bit for bit. */
dffd_status dffd_closest_build_parallel(dffd_closest* c, const double* xyz, uint32_t n_vertices,
                                        const uint32_t* triangles, uint32_t n_triangles,
                                        const dffd_parallel* par, uint32_t max_workers);
dffd_status dffd_closest_refit_parallel(dffd_closest* c, const double* xyz, uint32_t n_vertices,
                                        const uint32_t* triangles, uint32_t n_triangles,
                                        const dffd_parallel* par, uint32_t max_workers);

/* The closest point of the mesh to q. `hint` (a triangle index, or DFFD_CLOSEST_NONE) only
 * speeds up the search (its distance bounds it; without one, the triangle next to q in the
 * tree's Morton order does); the answer does not depend on it. The previous answer after a
 * small deformation is a good hint.
 * DFFD_ERR_STATE before a successful build; DFFD_ERR_INVALID_ARGUMENT for a NULL pointer, a
 * non-finite q or one beyond DFFD_CLOSEST_MAX_COORD, or a hint out of range. */
dffd_status dffd_closest_query(const dffd_closest* c, const double q[3], uint32_t hint,
                               dffd_closest_hit* hit);

/* The same, adding its work to *stats (which may be NULL). */
dffd_status dffd_closest_query_stats(const dffd_closest* c, const double q[3], uint32_t hint,
                                     dffd_closest_hit* hit, dffd_closest_stats* stats);

/* n queries: q holds 3 n coordinates, hints n triangle indices (or NULL: no hints), hits n
 * answers; stats may be NULL. Every input is checked before any answer is written. The same
 * answers as n single queries, bit for bit. Consecutive points are searched together, as packets
 * of up to 64, when at least 4 in a row lie within a box of a quarter of the mesh's size on every
 * axis (so sort the points, e.g. in Morton order, and hint them with the previous answers): on the
 * fit's scans this is about 1.5 times as fast as single queries. Otherwise one at a time. In
 * stats, a packet's node visit counts once, plus once per point whose own four box distances it
 * computes there (so the counts differ from single queries'). */
dffd_status dffd_closest_query_batch(const dffd_closest* c, uint32_t n, const double* q,
                                     const uint32_t* hints, dffd_closest_hit* hits,
                                     dffd_closest_stats* stats);

/* The point-triangle routine every query and the brute-force reference use: closest point of
 * the triangle (a, b, c) to q (Ericson, Real-Time Collision Detection, 5.1.5, with the
 * degenerate cases handled: a flat or zero-area triangle (smallest height below 2^-10 of the
 * longest edge) is answered by the better of its boundary and a triple-product projection, a
 * zero-length edge by its end point). Coordinates finite and within DFFD_CLOSEST_MAX_COORD;
 * never produces NaN. hit->triangle is set to DFFD_CLOSEST_NONE. */
void dffd_closest_point_triangle(const double q[3], const double a[3], const double b[3],
                                 const double c[3], dffd_closest_hit* hit);

#ifdef __cplusplus
}
#endif

#endif

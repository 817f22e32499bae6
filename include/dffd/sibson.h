/* dffd: 3D Sibson (natural-neighbour) coordinates.
 *
 * Sibson, "A brief description of natural neighbour interpolation", in Interpreting
 * Multivariate Data, 1981. For a query q inside the convex hull of the sites, the natural
 * neighbours are the vertices of the Delaunay tetrahedra whose circumspheres contain q (the
 * Bowyer-Watson conflict cavity, found with the same exact predicates and tie-break as the
 * triangulation), and
 *
 *     u_i(q) = vol(V+(q) ∩ V(P_i)) / vol(V+(q)),
 *
 * V+(q) the Voronoi cell q would have if inserted, V(P_i) the cell of site i before. Each
 * stolen volume is a sum of signed tetrahedra built from the circumcentres of the cavity's
 * tetrahedra (computed once at build and kept) and of the tetrahedra q would form with the
 * cavity's boundary faces; see src/sibson.cpp for the decomposition.
 *
 * Memory: fixed at init from the limits; queries never allocate.
 */
#ifndef DFFD_SIBSON_H
#define DFFD_SIBSON_H

#include <stddef.h>
#include <stdint.h>

#include "dffd/arena.h"
#include "dffd/delaunay.h"
#include "dffd/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct dffd_sibson_limits {
    uint32_t max_sites;     /* sites given to build */
    uint32_t max_tets;      /* tetrahedron slots of their triangulation */
    uint32_t max_cavity;    /* most tetrahedra in one query's conflict cavity */
    uint32_t max_neighbors; /* most natural neighbours of one query (at most 1024) */
} dffd_sibson_limits;

/* Fills *l with limits for n sites that fit the usual inputs (max_sites = n, the triangulation's
 * limits as dffd_delaunay_limits_default sets them, max_neighbors = min(n, 128), at least 1). */
void dffd_sibson_limits_default(dffd_sibson_limits* l, uint32_t n_sites);

typedef struct dffd_sibson_stats {
    uint64_t queries;         /* queries asked (valid arguments) */
    uint64_t inside;          /* queries with coordinates (on a site included) */
    uint64_t on_site;         /* queries exactly on a site */
    uint64_t outside;         /* queries outside the hull or on its boundary */
    uint64_t neighbors;       /* natural neighbours returned, summed over queries */
    uint64_t cavity_tets;     /* conflict tetrahedra, summed */
    uint32_t max_neighbors_seen; /* most natural neighbours of one query */
    uint32_t max_cavity_seen;    /* largest conflict cavity of one query */
} dffd_sibson_stats;

/* The fields are the implementation's (src/sibson.cpp), documented for reading: a caller reads
 * limits, dt (its counts and accessors, delaunay.h), out_index and out_weight after
 * dffd_deform_point, and stats, and changes none. */
typedef struct dffd_sibson {
    dffd_sibson_limits limits; /* as given to dffd_sibson_init */
    dffd_delaunay dt;      /* the sites' triangulation */
    double* circumcentre;  /* 3 per tetrahedron slot (finite ones), set by build */
    /* The circumsphere cache, 4 per slot, set by build: (k0, k1, k2, e), k = 2 (c - v0) rounded,
     * c the circumcentre and v0 the slot's vertex 0, |k_i - k*_i| <= e for the exact k* (e = +inf:
     * no fast test; src/sibson.cpp derives the bound). A query's cavity search takes an in-sphere
     * sign from it only when a forward error bound certifies it (src/delaunay.cpp), and asks the
     * exact predicate otherwise, so the answers are the same without it (see
     * dffd_sibson_use_sphere_cache). */
    double* sphere;
    double* face_centre;   /* per query: circumcentre of q with each cavity boundary face */
    uint32_t* pair_table;  /* per query: boundary faces by directed edge, local numbers */
    double* stolen;        /* per query: 12 x the stolen volume of each natural neighbour */
    double* rel;           /* per query: each natural neighbour's position relative to q and its
                              squared length (4 words each) */
    uint32_t* face_local;  /* per query: local numbers of each boundary face's vertices */
    uint32_t* neighbor;    /* per query: vertex id of each local number */
    uint32_t* out_index;   /* max_neighbors: result buffers for callers without their own */
    double* out_weight;    /* max_neighbors: the weights of out_index */
    uint32_t hint;         /* finite tetrahedron where the previous walk ended */
    uint32_t* grid;        /* start tetrahedra of a grid over the sites' box (jump-and-walk) */
    uint32_t grid_n;       /* cells per axis (grid_n^3 cells, fixed by max_tets) */
    double grid_lo[3];     /* the grid's lowest corner (the sites' box) */
    double grid_inv[3];    /* cells per unit length on each axis */
    int built;             /* nonzero after a successful build */
    dffd_sibson_stats stats; /* since the last build */
    uint32_t initialised;  /* set by a successful init; a call on an object without it returns
                              DFFD_ERR_STATE */
    uint32_t no_sphere_cache; /* nonzero: queries ignore the sphere cache (dffd_sibson_use_sphere_cache) */
} dffd_sibson;

/* Exact arena bytes of dffd_sibson_init for these limits; 0 if the limits are invalid. */
size_t dffd_sibson_size(const dffd_sibson_limits* limits);
dffd_status dffd_sibson_init(dffd_sibson* s, dffd_arena* arena, const dffd_sibson_limits* limits);

/* Triangulates the sites (copied) and computes the circumcentres and the sphere cache. Errors
 * as dffd_delaunay_build; DFFD_ERR_NUMERIC if a circumcentre is not finite. */
dffd_status dffd_sibson_build(dffd_sibson* s, const double* sites, uint32_t n);

/* Switches the queries' use of the sphere cache (on after init; stays as set across builds).
 * Off, every in-sphere decision of a query's cavity search goes through the exact predicates:
 * the same answers, bit for bit, more slowly; the reference the tests and the geometry fuzzer
 * compare the cache with. DFFD_ERR_STATE if s is not initialised. */
dffd_status dffd_sibson_use_sphere_cache(dffd_sibson* s, int enabled);

/* Natural neighbours of q and their Sibson coordinates, sorted by site index (the index in the
 * array given to build), written to index[0..*count) and weight[0..*count); at most `capacity`
 * entries. *volume receives vol(V+(q)) (0 for a query exactly on a site, which gets that site
 * with weight 1). Weights are >= 0 and sum to 1; a neighbour can have weight exactly 0 in
 * cospherical configurations. Status:
 *   DFFD_OK                      q strictly inside the convex hull of the sites,
 *   DFFD_ERR_OUTSIDE             q outside the hull or on its boundary (*count = 0),
 *   DFFD_ERR_CAPACITY            the cavity exceeds max_cavity, or the neighbours max_neighbors
 *                                or `capacity`,
 *   DFFD_ERR_INVALID_ARGUMENT    q not finite, NULL pointers,
 *   DFFD_ERR_NUMERIC             a volume came out non-finite or not positive (never a NaN out),
 *                                or the weights fail the linear-precision check (sum w (p - q)
 *                                above 1e-6 of the farthest neighbour's distance: a query a
 *                                rounding error inside the hull, whose cell is astronomically
 *                                large, cannot be computed accurately),
 *   DFFD_ERR_STATE               not built.
 * The walk starts from the nearer of the tetrahedron where the previous query ended and the
 * one stored for q's cell of a coarse grid built with the triangulation (jump-and-walk), so both
 * coherent and scattered queries walk a few steps only. */
dffd_status dffd_sibson_query(dffd_sibson* s, const double q[3], uint32_t* index, double* weight,
                              uint32_t capacity, uint32_t* count, double* volume);

#ifdef __cplusplus
}
#endif

#endif

/* dffd: the automatic control mesh, by quadric-error-metric edge collapse.
 *
 * Garland & Heckbert, "Surface simplification using quadric error metrics", SIGGRAPH 1997:
 * every vertex carries the quadric Q = sum of area-weighted squared distances to the planes of
 * the original triangles merged into it; the edge whose collapse costs least (Q_a + Q_b at the
 * best placement) goes first. Placement: the minimiser of the summed quadric (its 3x3 system
 * solved when well conditioned), else the best of the two endpoints and the midpoint (or only
 * the endpoints, on request); a candidate that fails a guard is replaced by the next best one.
 *
 * Open boundaries are preserved by boundary quadrics (Garland & Heckbert, "preserving
 * boundaries"): each boundary edge adds, to both its vertices, the plane through the edge
 * perpendicular to its triangle, weighted by boundary_weight * |edge|^2, so boundary vertices
 * slide along the boundary curve only (boundary vertices are not frozen). No collapse closes a
 * hole or changes the genus: the link condition (Dey, Edelsbrunner, Guha & Nekhayev, "Topology
 * preserving edge contraction", 1999), with the boundary coned to a virtual vertex, is checked
 * before every collapse.
 *
 * Guards (checked on every triangle of the two one-rings that survives the collapse):
 *   - topology: link condition (no non-manifold edge or vertex, no duplicate face, no closed
 *     hole, no boundary loop shorter than 3 edges, no collapse of a tetrahedron);
 *   - orientation: the triangle's normal may not turn by max_normal_turn_deg or more;
 *   - shape: the triangle's smallest angle must be at least min_angle_deg, or, for a triangle
 *     already below it in the input, at least what it was (a bad input triangle may improve
 *     or disappear, never worsen; no new triangle is ever created below the bound); a triangle
 *     whose smallest angle would be below ~1e-4 degrees (zero area) is always refused.
 *
 * Stopping: at target_vertices, or earlier when no legal collapse is left (outcome STUCK,
 * which is not an error: the mesh is valid, only larger than asked).
 *
 * Output (compacted, in the caller's coordinates): vertices in increasing order of the input
 * vertex that survived, triangles in increasing input order with the input's winding, and per
 * output vertex the input vertex nearest to it (Euclidean, ties to the lower index). A vertex
 * placed on an endpoint keeps that input vertex's coordinates bit for bit.
 *
 * Memory: everything is carved at init from the arena, sized by the limits; run never
 * allocates: 173 bytes per vertex and 113 bytes per triangle of the limits, plus 384 (the
 * head's 1487 / 2918 need 587 kB). The heap holds 3 T + 16 candidates; every live edge has at
 * most one valid candidate, so compacting a full heap (dropping stale entries) always frees room.
 *
 * Cost: about 12 us per collapse on one core (an 80k-vertex torus to 200 vertices in 1 s); the
 * nearest-input-vertex search sorts the input by x once and scans outwards per output vertex.
 *
 * The input must be a triangle mesh that is a 2-manifold, possibly with boundary: every edge in
 * one or two triangles, every vertex link one fan (a disk or half-disk), no duplicate
 * triangles, no triangle with a repeated vertex. Vertices used by no triangle are ignored.
 */
#ifndef DFFD_SIMPLIFY_H
#define DFFD_SIMPLIFY_H

#include <stddef.h>
#include <stdint.h>

#include "dffd/arena.h"
#include "dffd/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct dffd_simplify_limits {
    uint32_t max_vertices;  /* vertices of the input mesh (1 .. 2^31 - 2) */
    uint32_t max_triangles; /* triangles of the input mesh (1 .. 715827872) */
} dffd_simplify_limits;

typedef struct dffd_simplify_options {
    uint32_t target_vertices;   /* stop at this many vertices: 4 .. (used input vertices - 1);
                                   required (the default, 0, is refused) */
    double min_angle_deg;       /* shape guard, [0, 50]; default 15 */
    double max_normal_turn_deg; /* orientation guard, (0, 180]; default 90 (no flip) */
    double boundary_weight;     /* weight of the boundary planes, [0, 1e12]; default 100 */
    int endpoints_only;         /* 0 (default): quadric-optimal placement; 1: collapse onto an
                                   endpoint only, so every output vertex is an input vertex (control
                                   points exactly on the model, at a higher error) */
} dffd_simplify_options;

/* The defaults above, target_vertices 0: set it before a run. */
void dffd_simplify_options_default(dffd_simplify_options* o);

typedef enum dffd_simplify_outcome {
    DFFD_SIMPLIFY_NOT_RUN = 0,
    DFFD_SIMPLIFY_REACHED_TARGET = 1, /* vertices_out == target_vertices */
    DFFD_SIMPLIFY_STUCK = 2           /* vertices_out > target: no legal collapse remained */
} dffd_simplify_outcome;

typedef struct dffd_simplify_report {
    dffd_simplify_outcome outcome; /* NOT_RUN after a refused run */
    uint32_t vertices_in;   /* input vertices used by a triangle */
    uint32_t triangles_in;  /* input triangles */
    uint32_t vertices_out;  /* output vertices */
    uint32_t triangles_out; /* output triangles */
    uint32_t collapses;     /* edges collapsed */
    uint32_t heap_high_water; /* most candidates held at once */
    uint64_t heap_pushes;   /* candidates pushed */
    uint64_t stale_pops;        /* candidates dropped by their version stamps */
    uint64_t rejected_topology; /* link condition failed */
    uint64_t rejected_flip;     /* placements refused by the orientation guard */
    uint64_t rejected_shape;    /* placements refused by the shape guard */
    uint64_t deferred;          /* candidates re-queued with the cost of a fallback placement */
    uint32_t heap_compactions;      /* full heaps compacted (stale candidates dropped) */
    uint32_t boundary_vertices_out; /* output vertices on an open boundary */
    /* Error of an output vertex v: sqrt(Q_v(v) / W_v), the weighted RMS distance from v to the
     * planes merged into it (W_v the summed weights), in the caller's units. */
    double max_error;  /* the largest over the output vertices */
    double mean_error; /* their mean */
    double min_angle_in_deg;  /* smallest triangle angle of the input */
    double min_angle_out_deg; /* smallest triangle angle of the output */
} dffd_simplify_report;

/* One candidate collapse in the heap: valid while both vertices are alive and their version
 * stamps unchanged (lazy invalidation). */
typedef struct dffd_simplify_candidate {
    double cost;                   /* the collapse's quadric error at its placement */
    uint32_t a, b;                 /* a < b; b collapses into a */
    uint32_t version_a, version_b; /* the vertices' version stamps when it was pushed */
} dffd_simplify_candidate;

/* A caller reads limits, the output of the last successful run and its report, and changes
 * nothing; the working mesh is the implementation's (src/simplify/), documented for reading. */
typedef struct dffd_simplify {
    dffd_simplify_limits limits; /* as given to dffd_simplify_init */

    /* Working mesh (internal coordinates: (x - centre) / scale, scale a power of two). */
    double* pos;       /* 3 per vertex */
    double* quadric;   /* 11 per vertex: A (6, upper triangle), b (3), c, summed weight */
    uint32_t* version; /* per vertex, bumped when its candidates are renewed */
    uint32_t* origin;  /* per vertex: the input vertex whose position it has, or 0xffffffff */
    uint32_t* head;    /* per vertex: first corner (3 t + k) of its list, or 0xffffffff */
    uint32_t* mark;    /* per vertex scratch stamps */
    uint32_t* mark2;   /* per vertex: a second set of stamps, or edge counts */
    uint32_t* list;        /* per vertex scratch: vertex lists, the nearest-vertex order */
    uint8_t* vflags;       /* per vertex: alive, boundary */
    uint32_t* tri;         /* 3 per triangle: current vertex of each corner */
    uint32_t* corner_next; /* per corner: next corner of the same vertex */
    uint32_t* fmark;       /* per triangle scratch stamps */
    uint8_t* falive;       /* per triangle */
    dffd_simplify_candidate* heap; /* the candidates, a binary min-heap by (cost, a, b) */
    uint32_t heap_capacity;        /* 3 max_triangles + 16 */
    uint32_t heap_size;            /* candidates held */
    uint32_t stamp, fstamp, stamp2; /* the last stamps of mark, fmark and mark2 */

    /* Output of the last successful run. */
    double* out_xyz;      /* 3 per output vertex */
    uint32_t* out_tri;    /* 3 per output triangle */
    uint32_t* out_source; /* per output vertex: the nearest input vertex */
    double* out_error;    /* per output vertex: error as in the report */
    uint32_t n_out_vertices;  /* 0 after a failed run */
    uint32_t n_out_triangles; /* 0 after a failed run */

    dffd_simplify_report report; /* of the last run (zero after a refused one) */

    dffd_simplify_options options; /* of the current run */
    uint32_t n_vertices;           /* of the current input */
    uint32_t n_triangles;          /* of the current input */
    double centre[3];              /* internal coordinates: (x - centre) / scale */
    double scale;                  /* a power of two at least the used vertices' box diagonal */
    uint32_t initialised;  /* set by a successful init; a call on an object without it returns
                              DFFD_ERR_STATE */
} dffd_simplify;

/* Exact arena bytes dffd_simplify_init carves (buffer aligned to DFFD_ARENA_ALIGN); 0 if the
 * limits are invalid. */
size_t dffd_simplify_size(const dffd_simplify_limits* limits);

/* Carves every array; nothing is allocated later. DFFD_ERR_CAPACITY if the arena is too small,
 * DFFD_ERR_INVALID_ARGUMENT for NULL pointers or limits out of range. */
dffd_status dffd_simplify_init(dffd_simplify* s, dffd_arena* arena, const dffd_simplify_limits* limits);

/* Simplifies the mesh (n_vertices xyz triples, n_triangles index triples; read during the call
 * only) to options->target_vertices. DFFD_OK with report.outcome REACHED_TARGET or STUCK; can be
 * run again. Errors (nothing is output), with err's message and items (status.h; err may be
 * NULL; indices 0-based):
 *   DFFD_ERR_STATE             s not initialised;
 *   DFFD_ERR_INVALID_ARGUMENT  "null pointer"; "empty mesh"; "min_angle_deg not in [0, 50]" (and
 *                              likewise max_normal_turn_deg, boundary_weight, endpoints_only);
 *                              "non-finite vertex coordinate" (VERTEX); "vertex index out of
 *                              range" (TRIANGLE, and the index it holds: VALUE); "target vertex
 *                              count out of range" (the target: VALUE, and the vertices the
 *                              triangles use: COUNT; the target must be in 4 .. COUNT - 1);
 *   DFFD_ERR_CAPACITY          "mesh larger than the limits";
 *   DFFD_ERR_DEGENERATE        not a 2-manifold triangle mesh (see above): "triangle with a
 *                              repeated vertex" (TRIANGLE); "non-manifold edge" (its two
 *                              vertices: VERTEX, VERTEX, in increasing order); "non-manifold
 *                              vertex" (VERTEX); "duplicate triangle" (TRIANGLE, TRIANGLE). */
dffd_status dffd_simplify_run(dffd_simplify* s, const double* xyz, uint32_t n_vertices, const uint32_t* tri,
                              uint32_t n_triangles, const dffd_simplify_options* options, dffd_error* err);

#ifdef __cplusplus
}
#endif

#endif

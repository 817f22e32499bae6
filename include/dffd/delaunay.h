/* dffd: 3D Delaunay triangulation by incremental Bowyer-Watson insertion.
 *
 * Bowyer (1981) and Watson (1981): each new point removes the tetrahedra whose circumspheres
 * contain it (the conflict cavity) and joins itself to the cavity boundary. Points go in a
 * biased randomized insertion order (Amenta, Choi & Rote 2003) with a Hilbert order inside each
 * round, each one located by a visibility walk from the last tetrahedron created (Devillers, Pion &
 * Teillaud 2002). The predicates are exact with Simulation of Simplicity by input index
 * (predicates.h), so the result is the unique Delaunay triangulation of the perturbed points:
 * it does not depend on the insertion order and is the same on every machine.
 *
 * One vertex at infinity closes the hull: every hull facet is the base of an "infinite"
 * tetrahedron, so every tetrahedron has exactly four neighbours. Tetrahedra live in flat arrays
 * (4 vertex ids, 4 neighbour codes per slot); slots freed by a cavity are reused.
 *
 * Memory: everything is carved at init from the arena, sized by the limits; build never
 * allocates. The spatial sort runs in the (not yet used) tetrahedron array, so the arena cost is
 * 32 bytes per point plus 32 bytes per tetrahedron slot plus the cavity buffers (under 1 MB).
 */
#ifndef DFFD_DELAUNAY_H
#define DFFD_DELAUNAY_H

#include <stddef.h>
#include <stdint.h>

#include "dffd/arena.h"
#include "dffd/predicates.h"
#include "dffd/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DFFD_INFINITE_VERTEX 0xFFFFFFFFu /* the vertex at infinity: always at slot 3 of a tet */
#define DFFD_FREE_SLOT 0xFFFFFFFEu       /* vertex 0 of a free slot */
#define DFFD_DUPLICATE_BIT 0x80000000u   /* in a vertex's input: a skipped duplicate */

typedef struct dffd_delaunay_limits {
    uint32_t max_points; /* points given to build (at most 2^31 - 1) */
    uint32_t max_tets;   /* tetrahedron slots: finite + infinite + freed slots awaiting reuse
                            (at most 2^29 - 1) */
    uint32_t max_cavity; /* most tetrahedra in one conflict cavity */
} dffd_delaunay_limits;

/* Fills *l with limits for n points that fit the usual inputs: max_points = n, max_tets =
 * 7 n + 64 (uniform points need about 6.8 n), max_cavity = min(max_tets, 4096). Degenerate inputs
 * (cospherical, points on a curve) can need more; build then returns DFFD_ERR_CAPACITY and the
 * caller retries with larger limits. */
void dffd_delaunay_limits_default(dffd_delaunay_limits* l, uint32_t n_points);

typedef struct dffd_delaunay_stats {
    dffd_predicate_stats predicates; /* the stages that decided the predicates (predicates.h) */
    uint64_t walk_steps;      /* tetrahedra visited by the location walks */
    uint64_t cavity_tets;     /* sum of conflict cavity sizes */
    uint32_t max_cavity_seen; /* largest conflict cavity */
    uint32_t hull_insertions; /* points inserted outside the current hull */
} dffd_delaunay_stats;

/* A vertex record: 32 bytes, two to a cache line. */
typedef struct dffd_delaunay_vertex {
    double xyz[3];  /* the point, as given */
    uint32_t input; /* index in the caller's array, | DFFD_DUPLICATE_BIT for a skipped duplicate */
    uint32_t tag;   /* scratch of one insertion or query (local numbering); for a duplicate, the
                       internal id of the vertex it duplicates (dffd_delaunay_duplicate_of) */
} dffd_delaunay_vertex;

/* The fields are the implementation's (src/delaunay.cpp; the Sibson module's queries share its
 * scratch), documented for reading: a caller reads the counts, the stats and, through the
 * accessors below, the vertices and tetrahedra, and changes none. */
typedef struct dffd_delaunay {
    dffd_delaunay_limits limits; /* as given to dffd_delaunay_init */

    /* Points, in insertion order (internal vertex ids 0..n_points-1). */
    dffd_delaunay_vertex* verts;

    /* Tetrahedra, 8 words a slot (32 bytes: two to a cache line): 4 vertex ids, then 4
     * neighbour codes (neighbour slot << 2) | (its face index); face i is the one opposite
     * vertex i. Finite tetrahedra are positively oriented (orient3d > 0); an infinite one has
     * DFFD_INFINITE_VERTEX at slot 3 and its finite face (slots 0..2) seen from outside.
     * Bit 31 of the neighbour words is scratch of one insertion (clear between calls): read
     * them with dffd_delaunay_tet_neighbor. */
    uint32_t* tets;
    uint32_t slots_used;   /* slots ever handed out (the high-water mark of the arrays) */
    uint32_t free_head;    /* first free slot, linked through tet_n[4 t]; DFFD_FREE_SLOT = none */
    uint32_t free_count;   /* slots on the free list */

    uint32_t n_points;     /* points given to the last build */
    uint32_t n_vertices;   /* distinct points inserted */
    uint32_t n_duplicates; /* points skipped because a point of lower index is equal to them */
    uint32_t n_finite_tets; /* live finite tetrahedra */
    uint32_t n_tets;       /* live tetrahedra, finite and infinite */

    /* Scratch of one insertion, carved at init. */
    uint32_t* cav_tets;    /* conflict tetrahedra, max_cavity */
    uint32_t* cav_faces;   /* boundary faces: 6 words each, 2 max_cavity + 4 of them */
    uint32_t* edge_table;  /* open-addressing table joining new tetrahedra, 4 words a bucket */
    uint32_t* local_table; /* direct table joining them when the cavity is small */
    uint8_t* cav_local;    /* local numbers of the boundary faces' vertices, 4 per face */
    uint8_t* cav_inner;    /* per conflict tetrahedron: bit j set if its face j is inside the cavity */
    uint32_t cav_infinite; /* infinite tetrahedra in the last cavity */
    uint32_t inf_tag;      /* the tag of the vertex at infinity */
    uint32_t vert_epoch;   /* epoch of the vertex tags */
    uint32_t edge_stamp;   /* marks the edge table's buckets of the current insertion */
    uint32_t cav_face_cap; /* boundary faces cav_faces holds */
    uint32_t edge_mask;    /* edge table buckets - 1 (a power of two less one) */

    uint32_t last_tet;     /* a finite tetrahedron: where the next walk starts */
    uint32_t rng;          /* state of the walk's face-order generator (deterministic) */
    int built;             /* nonzero after a successful build */
    dffd_delaunay_stats stats; /* of the last build (and, in a Sibson object, its queries) */
    uint32_t initialised;  /* set by a successful init; a call on an object without it returns
                              DFFD_ERR_STATE */
} dffd_delaunay;

/* Exact arena bytes dffd_delaunay_init carves for these limits (buffer aligned to
 * DFFD_ARENA_ALIGN). 0 if the limits are invalid. */
size_t dffd_delaunay_size(const dffd_delaunay_limits* limits);

/* Carves the arrays; nothing is allocated later. DFFD_ERR_CAPACITY if the arena is too small,
 * DFFD_ERR_INVALID_ARGUMENT for NULL pointers or limits out of range. */
dffd_status dffd_delaunay_init(dffd_delaunay* dt, dffd_arena* arena,
                               const dffd_delaunay_limits* limits);

/* Triangulates n points (xyz interleaved; copied, the caller may free them afterwards).
 * Duplicates: of each set of equal points (equal coordinates by ==, so -0 equals +0) the one of
 * lowest input index is kept; the others are skipped, counted in n_duplicates and flagged in
 * their vertex record, and dffd_delaunay_duplicate_of names the kept vertex. The triangulation
 * is the one of the points with the later copies removed (the same tetrahedra, in input indices:
 * the symbolic perturbation ranks each kept point by its lowest index). Errors:
 *   DFFD_ERR_INVALID_ARGUMENT  a coordinate is NaN or infinite (nothing is built),
 *   DFFD_ERR_CAPACITY          more than max_points, or max_tets / max_cavity too small,
 *   DFFD_ERR_DEGENERATE        fewer than 4 affinely independent points,
 *   DFFD_ERR_NUMERIC           a location walk did not end (cannot happen with exact
 *                              predicates; reported rather than looping).
 * The object can be built again with other points (same limits). */
dffd_status dffd_delaunay_build(dffd_delaunay* dt, const double* xyz, uint32_t n);

/* Coordinates of internal vertex v (not the vertex at infinity). */
static inline const double* dffd_delaunay_point(const dffd_delaunay* dt, uint32_t v) {
    return dt->verts[v].xyz;
}
/* Index in the caller's array of internal vertex v. */
static inline uint32_t dffd_delaunay_input_index(const dffd_delaunay* dt, uint32_t v) {
    return dt->verts[v].input & ~DFFD_DUPLICATE_BIT;
}
/* Nonzero if internal vertex v was skipped as a duplicate of a point of lower input index. */
static inline int dffd_delaunay_is_duplicate(const dffd_delaunay* dt, uint32_t v) {
    return (dt->verts[v].input & DFFD_DUPLICATE_BIT) != 0;
}
/* The kept vertex equal to internal vertex v: for a duplicate, a vertex of the triangulation whose
 * input index is the lowest of its set of equal points (below v's); v itself otherwise. */
static inline uint32_t dffd_delaunay_duplicate_of(const dffd_delaunay* dt, uint32_t v) {
    return (dt->verts[v].input & DFFD_DUPLICATE_BIT) ? dt->verts[v].tag : v;
}

/* Vertex i (0..3) of slot t: an internal vertex id or DFFD_INFINITE_VERTEX. */
static inline uint32_t dffd_delaunay_tet_vertex(const dffd_delaunay* dt, uint32_t t, unsigned i) {
    return dt->tets[8 * (size_t)t + i];
}
/* Neighbour code across face i of slot t: (neighbour slot << 2) | neighbour's face. */
static inline uint32_t dffd_delaunay_tet_neighbor(const dffd_delaunay* dt, uint32_t t, unsigned i) {
    return dt->tets[8 * (size_t)t + 4 + i] & 0x7FFFFFFFu;
}
static inline int dffd_delaunay_is_free(const dffd_delaunay* dt, uint32_t t) {
    return dt->tets[8 * (size_t)t] == DFFD_FREE_SLOT;
}
static inline int dffd_delaunay_is_infinite(const dffd_delaunay* dt, uint32_t t) {
    return dt->tets[8 * (size_t)t + 3] == DFFD_INFINITE_VERTEX;
}

/* Finite tetrahedra as input indices, four per tetrahedron, positively oriented; writes at most
 * max_tets tetrahedra and returns how many there are (call with NULL to count). */
uint32_t dffd_delaunay_finite_tets(const dffd_delaunay* dt, uint32_t* out, uint32_t max_tets);

#ifdef __cplusplus
}
#endif

#endif

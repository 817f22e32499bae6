/* dffd: Dirichlet Free-Form Deformation: freeze and deform.
 *
 * Moccozet & Magnenat-Thalmann, "Dirichlet free-form deformations and their application to
 * hand simulation", Computer Animation 1997; Ilic & Fua, ECCV 2002, sections 2.2 and 3.1.
 *
 * Freeze: the control points are the control-mesh vertices followed by the 8 corners of the
 * bounding box of the model and the control mesh, enlarged about its centre (box_scale, 1.1 by
 * default), so every model vertex is strictly inside their convex hull. Every model vertex k gets
 * a sparse row of Sibson coordinates u_ki (sibson.h). Deform: moving the control points by dP_i
 * moves vertex k to p_k + sum_i u_ki dP_i.
 *
 * The binding holds the rows (compressed sparse rows: 4 + 8 bytes per natural neighbour), the
 * rest positions of vertices and control points, and optionally the model's triangles. It can be
 * saved to and loaded from a versioned, checksummed little-endian byte stream (format in
 * src/binding.cpp and the README), so a device can ship a precomputed binding.
 */
#ifndef DFFD_DFFD_H
#define DFFD_DFFD_H

#include <stddef.h>
#include <stdint.h>

#include "dffd/arena.h"
#include "dffd/sibson.h"
#include "dffd/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct dffd_freeze_options {
    int add_corners;  /* nonzero (default): add the 8 corners of the enlarged bounding box */
    double box_scale; /* enlargement of the bounding box about its centre (default 1.1, > 1) */
} dffd_freeze_options;

void dffd_freeze_options_default(dffd_freeze_options* o);

typedef struct dffd_binding_limits {
    uint32_t max_vertices;  /* model vertices */
    uint32_t max_controls;  /* control points, corners included */
    uint32_t max_entries;   /* natural neighbours summed over all vertices */
    uint32_t max_triangles; /* model triangles kept with the binding (0: none) */
} dffd_binding_limits;

#define DFFD_BINDING_MAX_LEVELS 4

/* A frozen model: the caller reads every field (the rows, the rest positions) and changes none
 * but through the calls below (or by filling triangles of a binding loaded without them). Empty
 * (n_vertices 0) after init and after a failed freeze or load. */
typedef struct dffd_binding {
    dffd_binding_limits limits; /* as given to dffd_binding_init */
    uint32_t n_vertices;      /* model vertices (rows) */
    uint32_t n_controls;      /* control points, corners included */
    uint32_t n_mesh_controls; /* the first n_mesh_controls are the control mesh's vertices */
    uint32_t n_entries;       /* natural neighbours summed over the rows */
    uint32_t n_triangles;     /* model triangles kept (0: none) */
    uint32_t flags;           /* DFFD_BINDING_CORNERS */
    double box_scale;         /* the corners' enlargement (0 without corners) */
    uint32_t* row_start;      /* n_vertices + 1: row k is [row_start[k], row_start[k+1]) */
    uint32_t* col;            /* control index of each entry, increasing within a row */
    double* weight;           /* Sibson coordinate of each entry; a row sums to 1 */
    double* rest;             /* 3 per vertex: rest positions */
    double* control_rest;     /* 3 per control point: rest positions */
    uint32_t* triangles;      /* 3 per triangle, 0-based vertex indices */
    /* Levels. A freeze's binding has one (level_controls[0] = n_controls, level_mesh_controls[0]
     * = n_mesh_controls). A coarse-to-fine fit's bindings merged into one (dffd_levels_merge) has
     * one per level: level l's control points are the next level_controls[l] after those of the
     * levels before it, the first level_mesh_controls[l] of them its control mesh's vertices (the
     * rest its 8 corners); each vertex's row then has an entry range per level, each summing to
     * 1, and deforming adds up every level's displacement. n_mesh_controls is level 0's. Such a
     * binding deforms and saves like any other, but does not fit (dffd_fit_run refuses it). */
    uint32_t n_levels;
    uint32_t level_controls[DFFD_BINDING_MAX_LEVELS];
    uint32_t level_mesh_controls[DFFD_BINDING_MAX_LEVELS];
    uint32_t initialised;  /* set by a successful init; a call on an object without it returns
                              DFFD_ERR_STATE */
} dffd_binding;

#define DFFD_BINDING_CORNERS 1u

size_t dffd_binding_size(const dffd_binding_limits* limits);
dffd_status dffd_binding_init(dffd_binding* b, dffd_arena* arena, const dffd_binding_limits* limits);

/* Fills *l with Sibson limits that fit a freeze with these binding limits: those of
 * dffd_sibson_limits_default for max_controls sites (0 sites for a NULL binding). */
void dffd_freeze_sibson_limits(dffd_sibson_limits* l, const dffd_binding_limits* binding);

/* Freezes the control points to the model. `s` is an initialised Sibson object whose limits
 * cover m (+ 8 with corners) sites; it is rebuilt here and left built on the control points
 * (usable by dffd_deform_point). triangles may be NULL (n_triangles = 0). On error the binding is
 * left empty (n_vertices = 0). Errors, with err's message and items (status.h; err may be NULL):
 *   DFFD_ERR_STATE             b or s not initialised;
 *   DFFD_ERR_INVALID_ARGUMENT  "null pointer"; "box_scale not a finite number above 1"; "no model
 *                              vertices"; "non-finite vertex coordinate" (VERTEX); "non-finite
 *                              control point coordinate" (POINT); "vertex index out of range"
 *                              (TRIANGLE, and the index it holds: VALUE);
 *   DFFD_ERR_CAPACITY          "more vertices, control points or triangles than the binding's
 *                              limits"; "more control points than the Sibson limits allow"; "the
 *                              binding's entries or the Sibson limits are too small for a vertex"
 *                              (VERTEX);
 *   DFFD_ERR_DEGENERATE        "every vertex and control point at the same place" (with corners);
 *                              "the control points span no volume (coplanar, collinear or
 *                              identical)" (without);
 *   DFFD_ERR_OUTSIDE           "vertex outside the control points' convex hull" (VERTEX: the
 *                              first one; only without corners);
 *   DFFD_ERR_NUMERIC           "a circumcentre of the control points is not finite"; "the Sibson
 *                              coordinates of a vertex cannot be computed accurately" (VERTEX). */
dffd_status dffd_freeze(dffd_binding* b, dffd_sibson* s, const double* model, uint32_t n,
                        const uint32_t* triangles, uint32_t n_triangles, const double* controls,
                        uint32_t m, const dffd_freeze_options* options, dffd_error* err);

/* p'_k = p_k + sum_i u_ki dP_i for every vertex: dP has 3 n_controls values, out 3 n_vertices.
 * Zero displacements give the rest positions bit for bit. */
dffd_status dffd_deform(const dffd_binding* b, const double* dP, double* out);

/* The same for any point q inside the control points' hull, through a Sibson object built on
 * the binding's control points (dffd_freeze leaves it so). DFFD_ERR_OUTSIDE outside the hull. */
dffd_status dffd_deform_point(dffd_sibson* s, const double* dP, const double q[3], double out[3]);

/* Stacks one-level bindings of one model into a binding of levels, laid out as a coarse-to-fine
 * fit's merged binding (dffd_levels_merge, levels.h): level l's control points follow those of
 * the levels before it, each vertex's row holds level 0's entries, then level 1's (their columns
 * moved past the earlier levels' control points), ...; the rest positions and the triangles are
 * level 0's (a later level is frozen where the levels before it moved the model: its own rest
 * positions are not kept). `like` (may be NULL) gives the result the flags, box_scale and each
 * level's count of control-mesh vertices of the binding the levels were frozen like (`dffd
 * transfer`: another model frozen to each level's control points, corners included, of a fit's
 * binding); it must have n_levels levels of the same control counts. Without it they are the
 * levels' own. A single level is copied. No allocation. Errors: DFFD_ERR_INVALID_ARGUMENT (null
 * pointers, n_levels 0 or above DFFD_BINDING_MAX_LEVELS, a level with more than one level itself,
 * levels of different vertex counts, `like` of other levels), DFFD_ERR_STATE (out or a level not
 * initialised), DFFD_ERR_CAPACITY (beyond out's limits: it is left empty). */
dffd_status dffd_binding_stack(dffd_binding* out, const dffd_binding* const* levels, uint32_t n_levels,
                               const dffd_binding* like);

/* Serialization (src/binding.cpp). The byte stream is little-endian on every machine. */
size_t dffd_binding_serialized_size(const dffd_binding* b);
dffd_status dffd_binding_save(const dffd_binding* b, unsigned char* out, size_t capacity,
                              size_t* written);
/* Reads the counts of a stream without loading it (to size the limits). DFFD_ERR_CORRUPT if the
 * header is not a dffd binding of a known version or disagrees with the stream's size. err (may
 * be NULL, status.h) then names the problem and where it is (OFFSET: the byte offset in the
 * stream): "truncated: shorter than the header" (the stream's size), "not a dffd binding (bad
 * magic)", "unknown binding version", "unknown header fields", "truncated: shorter than its
 * counts say" (the stream's size), "longer than its counts say" (where it should end);
 * DFFD_ERR_INVALID_ARGUMENT "null pointer". */
dffd_status dffd_binding_peek(const unsigned char* data, size_t size, dffd_binding_limits* needed,
                              dffd_error* err);
/* Loads a stream into an initialised binding (DFFD_ERR_STATE if it is not). DFFD_ERR_CORRUPT for
 * the header's faults (dffd_binding_peek), a bad checksum or inconsistent content; err (may be
 * NULL) names it: "checksum mismatch (the file is corrupt)" (no item: the bytes at fault are not
 * known), then with the byte offset of the field at fault (OFFSET): "inconsistent counts in the
 * header", "nonzero padding bytes", "row starts do
 * not span the entries", "row starts out of order", "column out of range or out of order",
 * "weight not in [0, 1]", "a row's weights do not sum to 1" (its first weight), "non-finite rest
 * position", "non-finite control position", "triangle index out of range"; DFFD_ERR_CAPACITY
 * "larger than the binding's limits" (the counts). On error the binding is left empty. */
dffd_status dffd_binding_load(dffd_binding* b, const unsigned char* data, size_t size, dffd_error* err);

#ifdef __cplusplus
}
#endif

#endif

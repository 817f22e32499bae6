/* dffd: the whole problem in one buffer: the binding, the freeze's Sibson workspace and the fit,
 * sized from one set of limits and carved from one arena. dffd_problem_size tells the bytes
 * before anything is known but the limits; nothing is allocated afterwards (README, "Embedded
 * use"). */
#ifndef DFFD_PROBLEM_H
#define DFFD_PROBLEM_H

#include <stddef.h>
#include <stdint.h>

#include "dffd/arena.h"
#include "dffd/dffd.h"
#include "dffd/fit.h"
#include "dffd/sibson.h"
#include "dffd/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct dffd_problem_limits {
    uint32_t max_vertices;          /* model vertices */
    uint32_t max_triangles;         /* model triangles */
    uint32_t max_controls;          /* control-mesh vertices (the freeze adds the 8 corners) */
    uint32_t max_control_triangles; /* control-mesh triangles */
    uint32_t max_observations;      /* 3D attractors */
    uint32_t max_observations2d;    /* 2D observations */
    uint32_t max_cameras;           /* cameras of the 2D observations */
    uint32_t max_workers;           /* parallel workers (0 or 1: one) */
    /* Natural neighbours summed over the model's vertices (the binding's entries). 0: 32 per
     * vertex (the bundled head averages 11.7, at most 19 with 10^4 control points); a freeze
     * that needs more returns DFFD_ERR_CAPACITY. */
    uint32_t max_entries;
    /* As dffd_fit_limits.max_envelope_blocks (0: the whole lower triangle, enough for any
     * control mesh; dffd_fit_envelope_blocks gives a binding's exact need). */
    uint64_t max_envelope_blocks;
    uint32_t max_landmarks;         /* landmark pairs (dffd_fit_data.landmarks) */
} dffd_problem_limits;

typedef struct dffd_problem {
    dffd_problem_limits limits; /* as given to dffd_problem_init */
    dffd_binding binding;       /* the frozen model (dffd_freeze fills it) */
    dffd_sibson sibson;         /* the freeze's workspace (and dffd_deform_point's) */
    dffd_fit fit;               /* the fit of the binding (dffd_fit_run) */
    uint32_t initialised;  /* set by a successful init; a call on an object without it returns
                              DFFD_ERR_STATE */
} dffd_problem;

/* Fill *l with the limits each part gets (max_entries resolved; all zero for invalid limits). */
void dffd_problem_binding_limits(dffd_binding_limits* l, const dffd_problem_limits* limits);
void dffd_problem_fit_limits(dffd_fit_limits* l, const dffd_problem_limits* limits);

/* Exact arena bytes dffd_problem_init carves (buffer aligned to DFFD_ARENA_ALIGN); 0 if the
 * limits are invalid (a zero vertex, triangle or control count, or a part's limits invalid). */
size_t dffd_problem_size(const dffd_problem_limits* limits);

/* Initialises the binding, the Sibson workspace and the fit from the arena, in that order.
 * DFFD_ERR_CAPACITY if the arena is too small (the arena then gets its bytes back and p is left
 * cleared, as every init leaves its object), DFFD_ERR_INVALID_ARGUMENT for NULL pointers or
 * invalid limits. Then:
 * dffd_freeze(&p->binding, &p->sibson, ...) and dffd_fit_run(&p->fit, &p->binding, ...). */
dffd_status dffd_problem_init(dffd_problem* p, dffd_arena* arena, const dffd_problem_limits* limits);

#ifdef __cplusplus
}
#endif

#endif

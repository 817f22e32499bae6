// dffd: the whole problem in one arena (see include/dffd/problem.h).
#include "dffd/problem.h"

#include <string.h>

#include "object.h"

namespace {

const uint32_t kCorners = 8;                // dffd_freeze's box corners
const uint64_t kDefaultEntriesPerVertex = 32;  // the head averages 11.7; 10^4 controls 18.7

bool valid(const dffd_problem_limits* l) {
    return l && l->max_vertices > 0 && l->max_triangles > 0 && l->max_controls > 0 &&
           l->max_controls <= UINT32_MAX - kCorners;
}

// Pads the arena to DFFD_ARENA_ALIGN, so that each part is laid out as its own size query
// assumes (from an aligned base): the parts' sizes then add up exactly.
dffd_status align_arena(dffd_arena* a) {
    void* unused = nullptr;
    return dffd_arena_carve(a, 0, DFFD_ARENA_ALIGN, &unused);
}

}  // namespace

extern "C" {

void dffd_problem_binding_limits(dffd_binding_limits* b, const dffd_problem_limits* l) {
    *b = dffd_binding_limits{0, 0, 0, 0};
    if (!valid(l)) return;
    const uint64_t e = l->max_entries ? l->max_entries : kDefaultEntriesPerVertex * l->max_vertices;
    b->max_vertices = l->max_vertices;
    b->max_controls = l->max_controls + kCorners;
    b->max_entries = e > UINT32_MAX ? UINT32_MAX : (uint32_t)e;
    b->max_triangles = l->max_triangles;
}

void dffd_problem_fit_limits(dffd_fit_limits* f, const dffd_problem_limits* l) {
    memset(f, 0, sizeof *f);
    if (!valid(l)) return;
    f->max_vertices = l->max_vertices;
    f->max_triangles = l->max_triangles;
    f->max_controls = l->max_controls + kCorners;
    f->max_control_triangles = l->max_control_triangles;
    f->max_observations = l->max_observations;
    f->max_observations2d = l->max_observations2d;
    f->max_cameras = l->max_cameras;
    f->max_workers = l->max_workers;
    f->max_envelope_blocks = l->max_envelope_blocks;
    f->max_landmarks = l->max_landmarks;
}

}  // extern "C"

namespace {

// The limits of the three parts.
struct Parts {
    dffd_binding_limits binding;
    dffd_sibson_limits sibson;
    dffd_fit_limits fit;
    explicit Parts(const dffd_problem_limits* l) {
        dffd_problem_binding_limits(&binding, l);
        dffd_freeze_sibson_limits(&sibson, &binding);
        dffd_problem_fit_limits(&fit, l);
    }
};

// The binding, the Sibson workspace and the fit, each from an aligned start, so that each is laid
// out as its own size query assumes (object.h).
dffd_status layout(dffd_problem* p, dffd_arena* arena, const dffd_problem_limits* l) {
    if (!valid(l)) return DFFD_ERR_INVALID_ARGUMENT;
    const Parts parts(l);
    dffd_status st = align_arena(arena);
    if (st == DFFD_OK) st = dffd_binding_init(&p->binding, arena, &parts.binding);
    if (st == DFFD_OK) st = align_arena(arena);
    if (st == DFFD_OK) st = dffd_sibson_init(&p->sibson, arena, &parts.sibson);
    if (st == DFFD_OK) st = align_arena(arena);
    if (st == DFFD_OK) st = dffd_fit_init(&p->fit, arena, &parts.fit);
    return st;
}

}  // namespace

extern "C" {

size_t dffd_problem_size(const dffd_problem_limits* l) { return dffd::measure<dffd_problem>(l, layout); }

dffd_status dffd_problem_init(dffd_problem* p, dffd_arena* arena, const dffd_problem_limits* l) {
    return dffd::init(p, arena, l, layout);
}

}  // extern "C"

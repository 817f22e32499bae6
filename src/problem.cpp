// dffd: the whole problem in one arena (see include/dffd/problem.h).
#include "dffd/problem.h"

#include <string.h>

namespace {

const uint32_t kCorners = 8;                // dffd_freeze's box corners
const uint64_t kDefaultEntriesPerVertex = 32;  // the head averages 11.7; 10^4 controls 18.7

size_t align_up(size_t n) { return (n + (DFFD_ARENA_ALIGN - 1)) & ~(size_t)(DFFD_ARENA_ALIGN - 1); }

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

dffd_binding_limits dffd_problem_binding_limits(const dffd_problem_limits* l) {
    dffd_binding_limits b{0, 0, 0, 0};
    if (!valid(l)) return b;
    const uint64_t e = l->max_entries ? l->max_entries : kDefaultEntriesPerVertex * l->max_vertices;
    b.max_vertices = l->max_vertices;
    b.max_controls = l->max_controls + kCorners;
    b.max_entries = e > UINT32_MAX ? UINT32_MAX : (uint32_t)e;
    b.max_triangles = l->max_triangles;
    return b;
}

dffd_fit_limits dffd_problem_fit_limits(const dffd_problem_limits* l) {
    dffd_fit_limits f{0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    if (!valid(l)) return f;
    f.max_vertices = l->max_vertices;
    f.max_triangles = l->max_triangles;
    f.max_controls = l->max_controls + kCorners;
    f.max_control_triangles = l->max_control_triangles;
    f.max_observations = l->max_observations;
    f.max_observations2d = l->max_observations2d;
    f.max_cameras = l->max_cameras;
    f.max_workers = l->max_workers;
    f.max_envelope_blocks = l->max_envelope_blocks;
    f.max_landmarks = l->max_landmarks;
    return f;
}

size_t dffd_problem_size(const dffd_problem_limits* l) {
    if (!valid(l)) return 0;
    const dffd_binding_limits bl = dffd_problem_binding_limits(l);
    const dffd_sibson_limits sl = dffd_freeze_sibson_limits(&bl);
    const dffd_fit_limits fl = dffd_problem_fit_limits(l);
    const size_t b = dffd_binding_size(&bl), s = dffd_sibson_size(&sl), f = dffd_fit_size(&fl);
    if (!b || !s || !f) return 0;
    if (b > SIZE_MAX / 4 || s > SIZE_MAX / 4 || f > SIZE_MAX / 4) return 0;
    return align_up(b) + align_up(s) + f;
}

dffd_status dffd_problem_init(dffd_problem* p, dffd_arena* arena, const dffd_problem_limits* l) {
    if (!p || !arena || !valid(l) || !dffd_problem_size(l)) return DFFD_ERR_INVALID_ARGUMENT;
    // Cleared first: a part that a failure left uninitialised is refused by the calls that use it
    // (DFFD_ERR_STATE), never read as garbage.
    memset(p, 0, sizeof *p);
    const dffd_binding_limits bl = dffd_problem_binding_limits(l);
    const dffd_sibson_limits sl = dffd_freeze_sibson_limits(&bl);
    const dffd_fit_limits fl = dffd_problem_fit_limits(l);
    dffd_status st = align_arena(arena);
    if (st == DFFD_OK) st = dffd_binding_init(&p->binding, arena, &bl);
    if (st == DFFD_OK) st = align_arena(arena);
    if (st == DFFD_OK) st = dffd_sibson_init(&p->sibson, arena, &sl);
    if (st == DFFD_OK) st = align_arena(arena);
    if (st == DFFD_OK) st = dffd_fit_init(&p->fit, arena, &fl);
    return st;
}

}  // extern "C"

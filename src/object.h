// dffd internal: the one convention of the core's objects (include/dffd/arena.h):
//
//   - a layout function carves the object's arrays in a fixed order,
//         dffd_status layout(Object* o, dffd_arena* a, const Limits* limits),
//     writing nothing into the arrays on a measuring arena (whose carves have no memory);
//   - the size query runs it on a measuring arena (measure): the bytes init takes, exactly;
//   - the init runs it on the caller's arena (init): all or nothing, and on success it records
//     the limits and that the init succeeded (o->initialised); the layout checks the limits
//     (DFFD_ERR_INVALID_ARGUMENT, which the size query turns into 0);
//   - every call on the object starts with DFFD_REQUIRE_INIT(o): DFFD_ERR_INVALID_ARGUMENT for
//     NULL, DFFD_ERR_STATE for an object no init succeeded on (zeroed, or cleared by a failed
//     init), before anything else is read;
//   - Carver carves a layout's arrays one after another, stopping at the first that fails;
//   - an opaque object (public: its limits and a pointer to a working struct that src/ defines)
//     carves that struct first, with carve_work.
#ifndef DFFD_OBJECT_H
#define DFFD_OBJECT_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <new>

#include "dffd/arena.h"
#include "dffd/status.h"

namespace dffd {

// What a successful init stores in `initialised` ("DFFD"): a zeroed or cleared object has 0.
constexpr uint32_t kInitialised = 0x44464644u;

template <class Object>
inline dffd_status init_state(const Object* o) {
    if (!o) return DFFD_ERR_INVALID_ARGUMENT;
    return o->initialised == kInitialised ? DFFD_OK : DFFD_ERR_STATE;
}

// The bytes layout carves for these limits from an aligned arena; 0 if it fails (limits too
// large to count).
template <class Object, class Limits, class Layout>
size_t measure(const Limits* limits, Layout layout) {
    dffd_arena m;
    dffd_arena_init_measure(&m);
    Object scratch;
    memset(&scratch, 0, sizeof scratch);
    if (layout(&scratch, &m, limits) != DFFD_OK) return 0;
    return m.high_water;
}

// Clears o and lays it out on the arena. On failure (DFFD_ERR_INVALID_ARGUMENT for NULL o or
// arena, or the layout's: invalid limits, a carve that does not fit) the arena gets its bytes
// back and o stays cleared (not initialised); on success o holds the limits and is initialised.
template <class Object, class Limits, class Layout>
dffd_status init(Object* o, dffd_arena* arena, const Limits* limits, Layout layout) {
    if (!o || !arena) return DFFD_ERR_INVALID_ARGUMENT;
    memset(o, 0, sizeof *o);
    const size_t mark = dffd_arena_mark(arena);
    const dffd_status st = layout(o, arena, limits);
    if (st != DFFD_OK) {
        dffd_arena_release(arena, mark);
        memset(o, 0, sizeof *o);
        return st;
    }
    o->limits = *limits;
    o->initialised = kInitialised;
    return DFFD_OK;
}

// Carves arrays in order: each call carves count elements (aligned to `align`, 0: the arena's
// alignment) into `field` (NULL on a measuring arena), unless an earlier one failed; status is
// the first failure.
struct Carver {
    dffd_arena* arena;
    dffd_status status = DFFD_OK;
    explicit Carver(dffd_arena* a) : arena(a) {}
    template <class T>
    Carver& operator()(T*& field, size_t count, size_t align) {
        if (status != DFFD_OK) return *this;
        void* p = nullptr;
        status = dffd_arena_carve(arena, sizeof(T) * count, align, &p);
        if (status == DFFD_OK) field = (T*)p;
        return *this;
    }
};

// An opaque object's working struct, carved as the layout's first array and zeroed; on a
// measuring arena (whose carves have no memory) `scratch` stands in for it. NULL if the carve
// fails (carve.status says why).
template <class Work>
Work* carve_work(Carver& carve, Work* scratch) {
    Work* w = nullptr;
    carve(w, 1, alignof(Work));
    if (carve.status != DFFD_OK) return nullptr;
    w = carve.arena->measuring ? scratch : new (w) Work;
    memset(w, 0, sizeof *w);
    return w;
}

}  // namespace dffd

// The first check of every call on an object o (see above).
#define DFFD_REQUIRE_INIT(o)                                        \
    do {                                                            \
        const dffd_status dffd_init_state_ = dffd::init_state(o);   \
        if (dffd_init_state_ != DFFD_OK) return dffd_init_state_;   \
    } while (0)

#endif

// dffd internal: running a module's tasks on the caller's workers (dffd/parallel.h) or inline.
//
// Every parallel pass of the core (the fit's closest-point passes, weights, assembly, matrix
// passes and factorisation panels; ICP's closest points; the closest-point hierarchy's leaves and
// levels) goes through run_tasks: each task writes only its own part, so the result is the same
// bits whichever worker runs which task and in what order, and the same as inline.
#ifndef DFFD_TASKS_H
#define DFFD_TASKS_H

#include <stdint.h>

#include "dffd/parallel.h"

namespace dffd {

// The workers a module may use: the caller's hook (NULL: none) and how many of its workers, at
// most the module's per-worker scratch copies. count is at least 1.
struct Workers {
    const dffd_parallel* par;
    uint32_t count;
};

// No workers: every task runs inline, as worker 0.
constexpr Workers kInline{nullptr, 1};

// The caller's hook as a module with `capacity` per-worker scratch copies uses it: a hook without
// a run function or with a single worker counts as none.
inline Workers workers_of(const dffd_parallel* par, uint32_t capacity) {
    if (!par || !par->run || par->workers <= 1) return kInline;
    return Workers{par, par->workers < capacity ? par->workers : capacity};
}

// Runs fn(ctx, t, worker) for t = 0 .. n - 1: on the workers when there are two or more and more
// than one task, else here in increasing t as worker 0.
inline void run_tasks(const Workers& w, uint32_t n, dffd_task_fn fn, void* ctx) {
    if (w.par && w.count > 1 && n > 1) {
        w.par->run(w.par->user, n, w.count, fn, ctx);
        return;
    }
    for (uint32_t t = 0; t < n; ++t) fn(ctx, t, 0);
}

}  // namespace dffd

#endif

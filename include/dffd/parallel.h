/* dffd: the seam through which the core may use several cores without knowing about threads.
 *
 * The core never creates threads. A caller that has workers (a thread pool on a host, the cores
 * of a device under an RTOS) hands the core a dffd_parallel; the core splits some of its work
 * (the fit's closest-point passes and its normal-matrix assembly) into tasks and asks `run` to
 * execute them. Each task writes only its own part of the core's memory, and per-worker scratch
 * is sized at init from the limits (max_workers), so the results are the same bits whatever the
 * number of workers, and whichever worker runs which task.
 *
 * platform/ provides a host implementation (dffd_platform_pool_*); without one (NULL, or
 * workers <= 1) the core runs the tasks itself, in order.
 */
#ifndef DFFD_PARALLEL_H
#define DFFD_PARALLEL_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* One task: `task` in 0 .. n_tasks - 1, `worker` in 0 .. workers - 1, the worker running it (two
 * tasks running at the same time have different workers). */
typedef void (*dffd_task_fn)(void* ctx, uint32_t task, uint32_t worker);

typedef struct dffd_parallel {
    uint32_t workers; /* workers available, the caller's thread included */
    /* Runs fn(ctx, t, w) once for every t < n_tasks, in any order, on at most max_workers
     * workers at once (w < max_workers; max_workers <= workers), and returns when all have
     * returned. Called from the thread that called the core, never from inside a task. */
    void (*run)(void* user, uint32_t n_tasks, uint32_t max_workers, dffd_task_fn fn, void* ctx);
    void* user;       /* passed to run as its first argument */
} dffd_parallel;

#ifdef __cplusplus
}
#endif

#endif

// dffd platform layer, host variant: a small POSIX thread pool behind the core's dffd_parallel
// hook. The caller's thread is worker 0 and takes tasks like the others; tasks are handed out
// one at a time from an atomic counter. Between jobs the workers spin for up to 2 ms (the fit's
// jobs come a fraction of a millisecond to a millisecond apart, and waking a sleeping thread
// costs tens of microseconds on a virtual machine) and then sleep on a condition variable.
//
// A job never waits for a worker that has not joined it: a worker joins (joined + 1) and only
// then checks that the job is still open; the caller, out of tasks, closes the job and waits for
// the workers that joined to leave. So a worker descheduled on a busy machine costs the job
// nothing (the caller does its share) instead of stalling it until the worker runs again.
#include "dffd/platform.h"

#include <pthread.h>
#include <sched.h>
#include <stdlib.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <new>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define DFFD_PAUSE() _mm_pause()
#elif defined(__aarch64__)
#define DFFD_PAUSE() __asm__ __volatile__("yield")
#else
#define DFFD_PAUSE() ((void)0)
#endif

struct dffd_platform_pool {
    uint32_t threads = 1;  // workers, the caller included
    pthread_t* tids = nullptr;
    uint32_t started = 0;
    pthread_mutex_t mu;
    pthread_cond_t cv_work, cv_done;
    // The current job.
    dffd_task_fn fn = nullptr;
    void* ctx = nullptr;
    uint32_t n_tasks = 0;
    uint32_t max_workers = 0;
    std::atomic<uint32_t> next{0};
    std::atomic<uint32_t> joined{0};       // pool threads inside the current job
    std::atomic<bool> open{false};         // the current job takes new workers
    std::atomic<uint64_t> generation{0};   // bumped (under mu) for each job and for the stop
    bool stop = false;                     // under mu
};

namespace {

// How long to spin before sleeping, in nanoseconds of the monotonic clock (read every 64 pauses:
// a pause takes from about 10 to about 50 ns depending on the processor). Measured on the fit at
// 10^4 observations on two threads: 20 000 pauses (0.23 ms here) cost 0.3 ms a fit in wake-ups.
constexpr uint64_t kSpinNs = 2000000;

uint64_t now_ns() {
    timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000ull + (uint64_t)ts.tv_nsec;
}

// After this long, the spin yields the processor every 64 pauses (sched_yield returns at once
// on an idle machine; on a loaded one it lets the other threads run instead of the spin).
constexpr uint64_t kYieldAfterNs = 50000;

// Spins while done() is false, for at most kSpinNs; returns done().
template <class Done>
bool spin_until(Done done) {
    if (done()) return true;
    const uint64_t t0 = now_ns();
    for (uint32_t s = 1;; ++s) {
        DFFD_PAUSE();
        if (done()) return true;
        if ((s & 63) == 0) {
            const uint64_t dt = now_ns() - t0;
            if (dt > kSpinNs) return false;
            if (dt > kYieldAfterNs) sched_yield();
        }
    }
}

struct WorkerArg {
    dffd_platform_pool* pool;
    uint32_t id;
};

void take_tasks(dffd_platform_pool* p, uint32_t id) {
    if (id >= p->max_workers) return;
    for (;;) {
        const uint32_t t = p->next.fetch_add(1, std::memory_order_relaxed);
        if (t >= p->n_tasks) return;
        p->fn(p->ctx, t, id);
    }
}

void* worker_main(void* arg) {
    dffd_platform_pool* p = ((WorkerArg*)arg)->pool;
    const uint32_t id = ((WorkerArg*)arg)->id;
    free(arg);
    uint64_t seen = 0;
    for (;;) {
        uint64_t g = seen;
        spin_until([&] { return (g = p->generation.load(std::memory_order_acquire)) != seen; });
        if (g == seen) {
            pthread_mutex_lock(&p->mu);
            while ((g = p->generation.load(std::memory_order_acquire)) == seen) pthread_cond_wait(&p->cv_work, &p->mu);
            pthread_mutex_unlock(&p->mu);
        }
        seen = g;
        pthread_mutex_lock(&p->mu);
        const bool stop = p->stop;
        pthread_mutex_unlock(&p->mu);
        if (stop) return nullptr;
        // Join, then look whether the job (this one or a newer one: its fields were written
        // before it opened) still takes workers.
        p->joined.fetch_add(1, std::memory_order_seq_cst);
        if (p->open.load(std::memory_order_seq_cst)) take_tasks(p, id);
        if (p->joined.fetch_sub(1, std::memory_order_seq_cst) == 1) {
            pthread_mutex_lock(&p->mu);
            pthread_cond_signal(&p->cv_done);
            pthread_mutex_unlock(&p->mu);
        }
    }
}

void pool_run(void* user, uint32_t n_tasks, uint32_t max_workers, dffd_task_fn fn, void* ctx) {
    dffd_platform_pool* p = (dffd_platform_pool*)user;
    if (p->started == 0 || n_tasks <= 1 || max_workers <= 1) {
        for (uint32_t t = 0; t < n_tasks; ++t) fn(ctx, t, 0);
        return;
    }
    p->fn = fn;
    p->ctx = ctx;
    p->n_tasks = n_tasks;
    p->max_workers = max_workers;
    p->next.store(0, std::memory_order_relaxed);
    p->open.store(true, std::memory_order_seq_cst);
    pthread_mutex_lock(&p->mu);
    p->generation.fetch_add(1, std::memory_order_release);
    pthread_cond_broadcast(&p->cv_work);
    pthread_mutex_unlock(&p->mu);
    take_tasks(p, 0);
    // Out of tasks: close the job, then wait for the workers inside it (they may still be
    // running a task) before the next job resets it.
    p->open.store(false, std::memory_order_seq_cst);
    if (!spin_until([&] { return p->joined.load(std::memory_order_seq_cst) == 0; })) {
        pthread_mutex_lock(&p->mu);
        while (p->joined.load(std::memory_order_seq_cst) != 0) pthread_cond_wait(&p->cv_done, &p->mu);
        pthread_mutex_unlock(&p->mu);
    }
}

}  // namespace

extern "C" {

uint32_t dffd_platform_cpus(void) {
    const long n = sysconf(_SC_NPROCESSORS_ONLN);
    return n < 1 ? 1u : (n > 256 ? 256u : (uint32_t)n);
}

dffd_platform_pool* dffd_platform_pool_create(uint32_t threads) {
    if (threads == 0) threads = dffd_platform_cpus();
    if (threads > 256) threads = 256;
    // malloc and placement new (not operator new): the pool is the platform's, freed with free.
    void* mem = malloc(sizeof(dffd_platform_pool));
    if (!mem) return nullptr;
    dffd_platform_pool* p = new (mem) dffd_platform_pool;
    pthread_mutex_init(&p->mu, nullptr);
    pthread_cond_init(&p->cv_work, nullptr);
    pthread_cond_init(&p->cv_done, nullptr);
    p->threads = threads;
    if (threads > 1) {
        p->tids = (pthread_t*)calloc(threads - 1, sizeof(pthread_t));
        if (!p->tids) {
            dffd_platform_pool_destroy(p);
            return nullptr;
        }
        for (uint32_t i = 1; i < threads; ++i) {
            WorkerArg* a = (WorkerArg*)malloc(sizeof(WorkerArg));
            if (!a) break;
            a->pool = p;
            a->id = i;
            if (pthread_create(&p->tids[i - 1], nullptr, worker_main, a) != 0) {
                free(a);
                break;
            }
            ++p->started;
        }
        if (p->started + 1 < threads) {  // could not start them all: fail cleanly
            dffd_platform_pool_destroy(p);
            return nullptr;
        }
    }
    return p;
}

void dffd_platform_pool_destroy(dffd_platform_pool* p) {
    if (!p) return;
    if (p->started) {
        pthread_mutex_lock(&p->mu);
        p->stop = true;
        p->generation.fetch_add(1, std::memory_order_release);
        pthread_cond_broadcast(&p->cv_work);
        pthread_mutex_unlock(&p->mu);
        for (uint32_t i = 0; i < p->started; ++i) pthread_join(p->tids[i], nullptr);
    }
    free(p->tids);
    pthread_cond_destroy(&p->cv_done);
    pthread_cond_destroy(&p->cv_work);
    pthread_mutex_destroy(&p->mu);
    p->~dffd_platform_pool();
    free(p);
}

dffd_parallel dffd_platform_pool_parallel(dffd_platform_pool* p) {
    dffd_parallel par;
    par.workers = p ? p->started + 1 : 1;
    par.run = pool_run;
    par.user = p;
    return par;
}

}  // extern "C"

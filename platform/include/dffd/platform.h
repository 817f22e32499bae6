/* dffd platform layer: the only code that knows about the operating system.
 *
 * The core (include/dffd, src/) never calls anything here; the CLI, the tests and the benchmarks
 * do. The host variant (platform/host) uses POSIX; a bare-metal variant provides the same clock
 * and logging hooks without files or heap.
 */
#ifndef DFFD_PLATFORM_H
#define DFFD_PLATFORM_H

#include <stddef.h>
#include <stdint.h>

#include "dffd/parallel.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Monotonic seconds since an arbitrary origin. */
double dffd_platform_seconds(void);

/* Init-time memory for arenas: DFFD_ARENA_ALIGN-aligned, zero-filled. NULL on failure. (On Linux
 * a block of 8 MiB or more is an anonymous mapping with transparent huge pages asked for: zeroed
 * by the kernel page by page on first touch, fewer TLB misses in a large arena.) */
void* dffd_platform_alloc(size_t bytes);
void dffd_platform_free(void* p);

/* Reads a whole regular file into a new buffer (freed with dffd_platform_free; one extra NUL byte
 * is appended, not counted in *size). Returns 0 on success, else nonzero with a message such as
 * "cannot open: No such file or directory" or "is a directory" in err. */
int dffd_platform_read_file(const char* path, unsigned char** data, size_t* size, char* err,
                            size_t errlen);

/* Atomic output: data goes to a temporary file beside `path`, which is renamed over `path` only
 * by dffd_platform_out_commit. Any failure (or dffd_platform_out_abort) removes the temporary, so
 * a failed run never leaves a half-written file. */
typedef struct dffd_platform_out dffd_platform_out;
dffd_platform_out* dffd_platform_out_open(const char* path, char* err, size_t errlen);
int dffd_platform_out_write(dffd_platform_out* o, const void* data, size_t size);
int dffd_platform_out_commit(dffd_platform_out* o, char* err, size_t errlen); /* closes; 0 = ok */
void dffd_platform_out_abort(dffd_platform_out* o);                           /* closes, removes */

/* Convenience: the whole content at once, atomically. 0 = ok. */
int dffd_platform_write_file(const char* path, const void* data, size_t size, char* err,
                             size_t errlen);

/* Online CPUs (at least 1). */
uint32_t dffd_platform_cpus(void);

/* A pool of `threads` workers, the calling thread included (0: one per online CPU), behind the
 * core's dffd_parallel hook: threads - 1 are started now and sleep between jobs. NULL when they
 * cannot be started. Destroy it from the thread that created it, when no job runs. */
typedef struct dffd_platform_pool dffd_platform_pool;
dffd_platform_pool* dffd_platform_pool_create(uint32_t threads);
void dffd_platform_pool_destroy(dffd_platform_pool* p);
/* The hook for the core's options (e.g. dffd_fit_options.parallel); valid while p lives. */
dffd_parallel dffd_platform_pool_parallel(dffd_platform_pool* p);

/* printf-style line to the diagnostic stream (stderr on the host). */
void dffd_platform_log(const char* fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 1, 2)))
#endif
    ;

#ifdef __cplusplus
}
#endif

#endif

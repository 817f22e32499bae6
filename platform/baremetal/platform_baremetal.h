/* dffd bare-metal platform: the hooks a device supplies (no files, no stdio, no heap).
 *
 * The core never calls the platform layer; this variant exists so that code written against
 * dffd/platform.h (a clock for the fit's phase times, a log line) links on a device. Files are
 * not available (every file call fails with a message), dffd_platform_alloc returns NULL (give
 * the core static buffers), there is one CPU and no pool. The clock and the log are the user's.
 */
#ifndef DFFD_PLATFORM_BAREMETAL_H
#define DFFD_PLATFORM_BAREMETAL_H

#include "dffd/platform.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The clock behind dffd_platform_seconds: seconds from any origin (e.g. a cycle counter divided
 * by the core clock). Without one, dffd_platform_seconds returns 0. */
void dffd_platform_set_clock(double (*seconds)(void* user), void* user);

/* Where dffd_platform_log's lines go (a UART, a ring buffer); without one they are dropped. The
 * line is formatted into a fixed 256-byte buffer (longer lines are cut). */
void dffd_platform_set_log(void (*write_line)(const char* line, void* user), void* user);

#ifdef __cplusplus
}
#endif

#endif

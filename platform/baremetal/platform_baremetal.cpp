// Bare-metal variant of the dffd platform layer (see platform_baremetal.h): the user's clock and
// log, no files, no heap, one CPU.
#include "platform_baremetal.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

namespace {

double (*g_clock)(void*) = nullptr;
void* g_clock_user = nullptr;
void (*g_log)(const char*, void*) = nullptr;
void* g_log_user = nullptr;

int no_files(char* err, size_t errlen) {
    if (err && errlen) {
        strncpy(err, "no files on this platform", errlen - 1);
        err[errlen - 1] = '\0';
    }
    return -1;
}

}  // namespace

extern "C" {

void dffd_platform_set_clock(double (*seconds)(void* user), void* user) {
    g_clock = seconds;
    g_clock_user = user;
}

void dffd_platform_set_log(void (*write_line)(const char* line, void* user), void* user) {
    g_log = write_line;
    g_log_user = user;
}

double dffd_platform_seconds(void) { return g_clock ? g_clock(g_clock_user) : 0.0; }

void* dffd_platform_alloc(size_t) { return nullptr; }
void dffd_platform_free(void*) {}

int dffd_platform_read_file(const char*, unsigned char** data, size_t* size, char* err, size_t errlen) {
    if (data) *data = nullptr;
    if (size) *size = 0;
    return no_files(err, errlen);
}

dffd_platform_out* dffd_platform_out_open(const char*, char* err, size_t errlen) {
    no_files(err, errlen);
    return nullptr;
}
int dffd_platform_out_write(dffd_platform_out*, const void*, size_t) { return -1; }
int dffd_platform_out_commit(dffd_platform_out*, char* err, size_t errlen) { return no_files(err, errlen); }
void dffd_platform_out_abort(dffd_platform_out*) {}

int dffd_platform_write_file(const char*, const void*, size_t, char* err, size_t errlen) {
    return no_files(err, errlen);
}

uint32_t dffd_platform_cpus(void) { return 1; }

dffd_platform_pool* dffd_platform_pool_create(uint32_t) { return nullptr; }
void dffd_platform_pool_destroy(dffd_platform_pool*) {}
dffd_parallel dffd_platform_pool_parallel(dffd_platform_pool*) {
    dffd_parallel p;
    p.workers = 1;
    p.run = nullptr;
    p.user = nullptr;
    return p;
}

void dffd_platform_log(const char* fmt, ...) {
    if (!g_log) return;
    char line[256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(line, sizeof line, fmt, ap);
    va_end(ap);
    g_log(line, g_log_user);
}

}  // extern "C"

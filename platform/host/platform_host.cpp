// Host (POSIX) variant of the dffd platform layer: clock, files, init-time memory, logging.
#include "dffd/platform.h"

#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>
#if defined(__linux__)
#include <sys/mman.h>
#endif

#include <new>

namespace {

// Blocks of dffd_platform_alloc and dffd_platform_read_file. Each starts kHeader bytes into what
// the system gave, after a header saying how to give it back: 0 for posix_memalign, else the
// length of an anonymous mapping. From kMapMin bytes on Linux the block is such a mapping, with
// transparent huge pages asked for (madvise: Debian's default setting serves only those who ask):
// an arena of hundreds of MB is then not cleared byte by byte (the kernel hands out zeroed pages
// on first touch, only those used), and its random accesses miss the TLB far less (bench_delaunay
// at 10^6 points, page faults included, with huge pages: delaunay_thp.csv against delaunay.csv).
// Smaller blocks come from posix_memalign.
constexpr size_t kHeader = 64;  // keeps DFFD_ARENA_ALIGN (16) and cache-line alignment
constexpr size_t kMapMin = (size_t)8 << 20;

unsigned char* block_alloc(size_t bytes, bool zero) {
    if (bytes > (size_t)-1 - kHeader - 4096) return nullptr;
#if defined(__linux__)
    if (bytes >= kMapMin) {
        const long ps = sysconf(_SC_PAGESIZE);
        const size_t page = ps > 0 ? (size_t)ps : 4096;
        const size_t total = (bytes + kHeader + page - 1) / page * page;
        void* m = mmap(nullptr, total, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
        if (m != MAP_FAILED) {
#if defined(MADV_HUGEPAGE)
            (void)madvise(m, total, MADV_HUGEPAGE);  // a hint: without it, ordinary pages
#endif
            unsigned char* base = (unsigned char*)m;
            const uint64_t len = total;
            memcpy(base, &len, sizeof len);
            return base + kHeader;
        }
    }
#endif
    void* p = nullptr;
    if (posix_memalign(&p, kHeader, bytes + kHeader) != 0) return nullptr;
    unsigned char* base = (unsigned char*)p;
    const uint64_t len = 0;
    memcpy(base, &len, sizeof len);
    if (zero) memset(base + kHeader, 0, bytes);
    return base + kHeader;
}

void block_free(void* q) {
    if (!q) return;
    unsigned char* base = (unsigned char*)q - kHeader;
    uint64_t len;
    memcpy(&len, base, sizeof len);
#if defined(__linux__)
    if (len) {
        munmap(base, (size_t)len);
        return;
    }
#endif
    free(base);
}

void set_err(char* err, size_t errlen, const char* what, int e) {
    if (!err || errlen == 0) return;
    if (e) snprintf(err, errlen, "%s: %s", what, strerror(e));
    else snprintf(err, errlen, "%s", what);
}

}  // namespace

extern "C" {

double dffd_platform_seconds(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void* dffd_platform_alloc(size_t bytes) { return block_alloc(bytes ? bytes : 1, true); }

void dffd_platform_free(void* p) { block_free(p); }

int dffd_platform_read_file(const char* path, unsigned char** data, size_t* size, char* err,
                            size_t errlen) {
    *data = nullptr;
    *size = 0;
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        set_err(err, errlen, "cannot open", errno);
        return 1;
    }
    struct stat st;
    if (fstat(fd, &st) != 0) {
        set_err(err, errlen, "cannot stat", errno);
        close(fd);
        return 1;
    }
    if (S_ISDIR(st.st_mode)) {
        set_err(err, errlen, "is a directory", 0);
        close(fd);
        return 1;
    }
    if (!S_ISREG(st.st_mode)) {
        set_err(err, errlen, "not a regular file", 0);
        close(fd);
        return 1;
    }
    size_t n = (size_t)st.st_size;
    unsigned char* buf = n < (size_t)-1 ? block_alloc(n + 1, false) : nullptr;
    if (!buf) {
        set_err(err, errlen, "out of memory reading file", 0);
        close(fd);
        return 1;
    }
    size_t got = 0;
    while (got < n) {
        ssize_t r = read(fd, buf + got, n - got);
        if (r < 0) {
            if (errno == EINTR) continue;
            set_err(err, errlen, "read error", errno);
            block_free(buf);
            close(fd);
            return 1;
        }
        if (r == 0) break;  // file shrank: take what is there
        got += (size_t)r;
    }
    close(fd);
    buf[got] = 0;
    *data = buf;
    *size = got;
    return 0;
}

struct dffd_platform_out {
    FILE* f;
    char* path;
    char* tmp;
    int failed;
};

dffd_platform_out* dffd_platform_out_open(const char* path, char* err, size_t errlen) {
    size_t n = strlen(path);
    dffd_platform_out* o = new (std::nothrow) dffd_platform_out();
    if (!o) {
        set_err(err, errlen, "out of memory", 0);
        return nullptr;
    }
    o->path = (char*)malloc(n + 1);
    o->tmp = (char*)malloc(n + 32);
    if (!o->path || !o->tmp) {
        free(o->path);
        free(o->tmp);
        delete o;
        set_err(err, errlen, "out of memory", 0);
        return nullptr;
    }
    memcpy(o->path, path, n + 1);
    snprintf(o->tmp, n + 32, "%s.tmp%ld", path, (long)getpid());
    o->f = fopen(o->tmp, "wb");
    o->failed = 0;
    if (!o->f) {
        set_err(err, errlen, "cannot create output", errno);
        free(o->path);
        free(o->tmp);
        delete o;
        return nullptr;
    }
    return o;
}

int dffd_platform_out_write(dffd_platform_out* o, const void* data, size_t size) {
    if (o->failed) return 1;
    if (size && fwrite(data, 1, size, o->f) != size) o->failed = errno ? errno : EIO;
    return o->failed ? 1 : 0;
}

static void out_free(dffd_platform_out* o) {
    free(o->path);
    free(o->tmp);
    delete o;
}

int dffd_platform_out_commit(dffd_platform_out* o, char* err, size_t errlen) {
    int e = o->failed;
    if (fflush(o->f) != 0 && !e) e = errno ? errno : EIO;
    if (fclose(o->f) != 0 && !e) e = errno ? errno : EIO;
    if (!e && rename(o->tmp, o->path) != 0) e = errno ? errno : EIO;
    if (e) {
        unlink(o->tmp);
        set_err(err, errlen, "cannot write output", e);
        out_free(o);
        return 1;
    }
    out_free(o);
    return 0;
}

void dffd_platform_out_abort(dffd_platform_out* o) {
    if (!o) return;
    fclose(o->f);
    unlink(o->tmp);
    out_free(o);
}

int dffd_platform_write_file(const char* path, const void* data, size_t size, char* err,
                             size_t errlen) {
    dffd_platform_out* o = dffd_platform_out_open(path, err, errlen);
    if (!o) return 1;
    if (dffd_platform_out_write(o, data, size) != 0) {
        set_err(err, errlen, "cannot write output", o->failed);
        dffd_platform_out_abort(o);
        return 1;
    }
    return dffd_platform_out_commit(o, err, errlen);
}

void dffd_platform_log(const char* fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
}

}  // extern "C"

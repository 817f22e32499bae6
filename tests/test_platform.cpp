// The host platform layer's memory (platform/host/platform_host.cpp): dffd_platform_alloc's
// blocks below and above the size from which they are huge-page mappings (8 MiB), and the file
// buffers that dffd_platform_free also releases.
#include <doctest/doctest.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <string>
#include <vector>

#include "dffd/arena.h"
#include "dffd/delaunay.h"
#include "dffd/platform.h"

namespace {

// Every byte of [p, p + n) is 0: whole words where aligned, then the tail.
bool all_zero(const unsigned char* p, size_t n) {
    size_t i = 0;
    for (; i + 8 <= n; i += 8) {
        uint64_t w;
        memcpy(&w, p + i, 8);
        if (w) return false;
    }
    for (; i < n; ++i)
        if (p[i]) return false;
    return true;
}

}  // namespace

TEST_CASE("platform alloc: aligned, zero-filled and writable to the end, either side of 8 MiB") {
    // Small (malloc's bins), medium, just below and at the mapped size, an odd size above it.
    const size_t sizes[] = {1, 100, 4096, 100000, ((size_t)8 << 20) - 1, (size_t)8 << 20,
                            ((size_t)8 << 20) + 12345, (size_t)64 << 20};
    for (size_t n : sizes) {
        CAPTURE(n);
        unsigned char* p = (unsigned char*)dffd_platform_alloc(n);
        REQUIRE(p != nullptr);
        CHECK((uintptr_t)p % DFFD_ARENA_ALIGN == 0);
        CHECK(all_zero(p, n));
        memset(p, 0xa5, n);  // writable to the last byte
        unsigned char* q = (unsigned char*)dffd_platform_alloc(n);
        REQUIRE(q != nullptr);
        CHECK((q + n <= p || p + n <= q));  // another block
        dffd_platform_free(q);
        dffd_platform_free(p);
        // Zero again where a dirty block of the same size was just freed (malloc hands it out
        // again: only the clearing makes this hold below 8 MiB).
        for (int round = 0; round < 2; ++round) {
            unsigned char* r = (unsigned char*)dffd_platform_alloc(n);
            REQUIRE(r != nullptr);
            CHECK(all_zero(r, n));
            memset(r, 0x5a, n);
            dffd_platform_free(r);
        }
    }
    void* z = dffd_platform_alloc(0);  // a block of its own, not NULL
    CHECK(z != nullptr);
    dffd_platform_free(z);
    dffd_platform_free(nullptr);  // a no-op
}

TEST_CASE("platform alloc: a mapped block carries an arena and a Delaunay build") {
    const uint32_t n = 40000;
    dffd_delaunay_limits l;
    dffd_delaunay_limits_default(&l, n);
    const size_t bytes = dffd_delaunay_size(&l);
    REQUIRE(bytes >= ((size_t)8 << 20));  // the mapped kind
    void* mem = dffd_platform_alloc(bytes);
    REQUIRE(mem != nullptr);
    dffd_arena a;
    dffd_arena_init(&a, mem, bytes);
    dffd_delaunay dt;
    REQUIRE(dffd_delaunay_init(&dt, &a, &l) == DFFD_OK);
    uint32_t x = 12345;  // xorshift32: fixed points
    std::vector<double> xyz(3 * (size_t)n);
    for (uint32_t i = 0; i < 3 * n; ++i) {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        xyz[i] = (double)(x >> 8) / 16777216.0;
    }
    CHECK(dffd_delaunay_build(&dt, xyz.data(), n) == DFFD_OK);
    CHECK(dt.n_points == n);
    CHECK(dt.n_finite_tets > 5 * n);  // about 6.7 a point for uniform points
    dffd_platform_free(mem);
}

TEST_CASE("platform read_file: the bytes and a NUL, freed by dffd_platform_free") {
    char path[] = "/tmp/dffd_test_platform_XXXXXX";
    FILE* f = nullptr;
    {
        const int fd = mkstemp(path);
        REQUIRE(fd >= 0);
        f = fdopen(fd, "wb");
        REQUIRE(f != nullptr);
    }
    // Small, then large enough for the mapped kind (the buffer is n + 1 bytes).
    for (size_t n : {(size_t)5, (size_t)9 << 20}) {
        CAPTURE(n);
        std::string data(n, '\0');
        for (size_t i = 0; i < n; ++i) data[i] = (char)('a' + i % 26);
        f = freopen(path, "wb", f);
        REQUIRE(f != nullptr);
        REQUIRE(fwrite(data.data(), 1, n, f) == n);
        REQUIRE(fflush(f) == 0);
        unsigned char* got = nullptr;
        size_t size = 0;
        char err[256] = "";
        REQUIRE(dffd_platform_read_file(path, &got, &size, err, sizeof err) == 0);
        REQUIRE(got != nullptr);
        CHECK(size == n);
        CHECK(memcmp(got, data.data(), n) == 0);
        CHECK(got[n] == 0);
        dffd_platform_free(got);
    }
    fclose(f);
    remove(path);
    unsigned char* none = nullptr;
    size_t size = 7;
    char err[256] = "";
    CHECK(dffd_platform_read_file("/nonexistent/dffd", &none, &size, err, sizeof err) != 0);
    CHECK(none == nullptr);
    CHECK(size == 0);
    CHECK(std::string(err).find("cannot open") != std::string::npos);
}

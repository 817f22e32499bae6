// Helpers shared by the test suites: a seeded generator (same numbers on every machine), a
// hash of bytes, and a minimal OBJ vertex loader independent of dffd::io.
#ifndef DFFD_TESTS_TEST_UTIL_H
#define DFFD_TESTS_TEST_UTIL_H

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "dffd/synth/rng.h"

namespace test_util {

using dffd_synth::Rng;  // dffd/synth/rng.h

// A tiny OBJ reader ("v x y z" and "f i j k ..." with optional /vt/vn, polygons fanned),
// independent of dffd::io, appending to xyz and tri. false when the file cannot be opened or
// has no triangle.
inline bool read_obj(const char* path, std::vector<double>& xyz, std::vector<uint32_t>& tri) {
    FILE* f = std::fopen(path, "rb");
    if (!f) return false;
    char line[1024];
    std::vector<uint32_t> idx;
    while (std::fgets(line, sizeof line, f)) {
        if (line[0] == 'v' && line[1] == ' ') {
            double x, y, z;
            if (std::sscanf(line + 2, "%lf %lf %lf", &x, &y, &z) == 3) xyz.insert(xyz.end(), {x, y, z});
        } else if (line[0] == 'f' && line[1] == ' ') {
            idx.clear();
            char* s = line + 2;
            for (;;) {
                while (*s == ' ' || *s == '\t') ++s;
                if (*s < '0' || *s > '9') break;
                idx.push_back((uint32_t)std::strtoul(s, &s, 10) - 1);
                while (*s && *s != ' ' && *s != '\t' && *s != '\n' && *s != '\r') ++s;
            }
            for (size_t k = 2; k < idx.size(); ++k) tri.insert(tri.end(), {idx[0], idx[k - 1], idx[k]});
        }
    }
    std::fclose(f);
    return !tri.empty();
}

// Arena memory for the suites: bytes whose first one is DFFD_ARENA_ALIGN-aligned, so that a size
// query's figure is exactly what an init carves. A std::vector<unsigned char> is only as aligned
// as malloc: 16 bytes on 64-bit glibc, 8 on 32-bit ARM (tools/run.sh cross armhf).
class ArenaBuffer {
  public:
    ArenaBuffer() = default;
    explicit ArenaBuffer(size_t n) { assign(n, 0); }
    void assign(size_t n, unsigned char value) {
        Chunk c;
        for (unsigned char& x : c.b) x = value;
        chunks_.assign((n + sizeof(Chunk) - 1) / sizeof(Chunk), c);
        n_ = n;
    }
    unsigned char* data() { return chunks_.empty() ? nullptr : chunks_[0].b; }
    const unsigned char* data() const { return chunks_.empty() ? nullptr : chunks_[0].b; }
    size_t size() const { return n_; }
    bool empty() const { return n_ == 0; }
    unsigned char& operator[](size_t i) { return data()[i]; }

  private:
    struct alignas(16) Chunk {
        unsigned char b[16];
    };
    std::vector<Chunk> chunks_;
    size_t n_ = 0;
};

inline uint64_t fnv1a(const void* data, size_t n) {
    const unsigned char* p = (const unsigned char*)data;
    uint64_t h = 1469598103934665603ull;
    for (size_t i = 0; i < n; ++i) {
        h ^= p[i];
        h *= 1099511628211ull;
    }
    return h;
}

// Reads the "v x y z" lines of an OBJ file.
inline bool load_vertices(const char* path, std::vector<double>& xyz) {
    FILE* f = std::fopen(path, "rb");
    if (!f) return false;
    char line[512];
    while (std::fgets(line, sizeof line, f)) {
        if (line[0] != 'v' || line[1] != ' ') continue;
        double x, y, z;
        if (std::sscanf(line + 2, "%lf %lf %lf", &x, &y, &z) == 3) {
            xyz.push_back(x);
            xyz.push_back(y);
            xyz.push_back(z);
        }
    }
    std::fclose(f);
    return !xyz.empty();
}

}  // namespace test_util

#endif

// splitmix64 (Steele, Lea & Flood 2014): the same numbers on every machine, for the synthetic
// data of the CLI, the benchmarks and the tests.
#ifndef DFFD_SYNTH_RNG_H
#define DFFD_SYNTH_RNG_H

#include <cmath>
#include <cstdint>

#include "dffd/detmath.h"

namespace dffd_synth {

struct Rng {
    uint64_t s;
    explicit Rng(uint64_t seed) : s(seed) {}
    uint64_t next() {
        uint64_t z = (s += 0x9e3779b97f4a7c15ull);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
        return z ^ (z >> 31);
    }
    double uniform() { return (double)(next() >> 11) * 0x1.0p-53; }  // [0, 1)
    uint32_t below(uint32_t n) { return (uint32_t)(((next() >> 32) * (uint64_t)n) >> 32); }
    double normal() {  // Box-Muller, with the core's log and cos: the same bits on every machine
        double u1 = uniform(), u2 = uniform();
        if (u1 < 1e-300) u1 = 1e-300;
        return std::sqrt(-2.0 * dffd_log(u1)) * dffd_cos(6.283185307179586 * u2);
    }
};

}  // namespace dffd_synth

#endif

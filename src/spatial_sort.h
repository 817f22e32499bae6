// dffd internal: spatially coherent orders: the Delaunay triangulation's insertion order, and
// the Morton order of the fit's and ICP's closest-point queries.
//
// Biased randomized insertion order (BRIO; Amenta, Choi & Rote, "Incremental constructions con
// BRIO", SoCG 2003): points are split into rounds of geometrically growing size by a
// deterministic hash of their index, and ordered inside each round along a Hilbert curve
// (Skilling, "Programming the Hilbert curve", AIP Conf. Proc. 707, 2004) so that consecutive
// points are close and each location walk is short.
#ifndef DFFD_SPATIAL_SORT_H
#define DFFD_SPATIAL_SORT_H

#include <stdint.h>

namespace dffd {

// The low 21 bits of v spread to every third bit (bit i to bit 3 i): a Morton code's part for one
// axis, x | y << 1 | z << 2.
inline uint64_t morton_spread_21(uint64_t v) {
    v &= 0x1FFFFF;
    v = (v | v << 32) & 0x1F00000000FFFFull;
    v = (v | v << 16) & 0x1F0000FF0000FFull;
    v = (v | v << 8) & 0x100F00F00F00F00Full;
    v = (v | v << 4) & 0x10C30C30C30C30C3ull;
    v = (v | v << 2) & 0x1249249249249249ull;
    return v;
}

// Hilbert index of a point of the grid [0, 2^bits)^3, bits <= 10.
uint32_t hilbert_index_3d(uint32_t x, uint32_t y, uint32_t z, unsigned bits);

// Writes into `order` the n input indices in insertion order. scratch_a and scratch_b each hold
// n uint64 values. Pure function of the coordinates: the same order on every machine. The
// coordinates must be finite.
void brio_hilbert_order(const double* xyz, uint32_t n, uint32_t* order, uint64_t* scratch_a,
                        uint64_t* scratch_b);

// Writes into `order` the n indices sorted by the Morton code of their point (10 bits an axis
// over the points' bounding box), ties by index: consecutive points are close in space. key,
// key2 and idx2 hold n uint32 each (scratch). Pure function of the coordinates (finite).
void morton_order_3d(const double* xyz, uint32_t n, uint32_t* order, uint32_t* key, uint32_t* key2,
                     uint32_t* idx2);

// Stable LSD radix sort of (key, val) pairs by the low 30 bits of key (3 passes of 10 bits; the
// keys must be below 2^30): equal keys keep their order. key2 and val2: n each, scratch. The
// result is in key and val.
void radix_sort_30(uint32_t* key, uint32_t* val, uint32_t* key2, uint32_t* val2, uint32_t n);

}  // namespace dffd

#endif

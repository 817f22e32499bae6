// dffd internal: the pieces of the Bowyer-Watson insertion that the Sibson coordinates reuse
// (location walk and exact conflict cavity), so both see the same predicates and tie-breaks.
#ifndef DFFD_DELAUNAY_INTERNAL_H
#define DFFD_DELAUNAY_INTERNAL_H

#include "dffd/delaunay.h"

namespace dffd {

// Index used for the symbolic perturbation of a query point that is not a vertex: larger than
// every vertex index, so a query exactly on a circumsphere counts as outside it.
constexpr uint32_t kQueryIndex = 0x7fffffffu;

// Bit 31 of a neighbour word: an insertion's scratch mark; the rest is the neighbour code.
constexpr uint32_t kFlag = 0x80000000u;
constexpr uint32_t kCodeMask = 0x7fffffffu;

inline bool tet_is_infinite(const dffd_delaunay* dt, uint32_t t) {
    return dt->tets[8 * (size_t)t + 3] == DFFD_INFINITE_VERTEX;
}

// Visibility walk from the finite tetrahedron `start` towards p. On success *tet is a finite
// tetrahedron whose closure contains p, or an infinite one whose hull facet p sees strictly.
// *on_face (if not NULL) tells whether p lies on a face plane of the finite *tet, i.e. on its
// boundary: only then can another walk end in another tetrahedron.
dffd_status dt_locate(dffd_delaunay* dt, const double* p, uint32_t start, uint32_t* tet,
                      bool* on_face);

// Conflict cavity of p (perturbation index p_index) grown from `seed`, which must be in conflict
// (dt_locate's answer is). Fills dt->cav_tets (*n_tets of them, flagged in their word 4; the
// tested neighbours outside the cavity are flagged in their word 5)
// and dt->cav_faces (*n_faces records of 6 words: the tetrahedron joining the boundary face to
// `new_vertex` as 4 vertex ids, positively oriented; (cavity tet << 2) | face; the code of the
// neighbour outside the cavity). DFFD_ERR_CAPACITY if the cavity exceeds max_cavity.
//
// spheres (NULL: none; the Sibson object's cache, src/sibson.cpp): per slot, the circumsphere as
// 4 doubles (k0, k1, k2, e): k = 2 (c - v0) rounded, c the circumcentre and v0 the slot's vertex
// 0, with |k_i - k*_i| <= e for the exact k* (e = +inf: no fast test). A point x (relative to v0)
// is inside iff |x|^2 - x.k* < 0; the search takes that sign from the cache only when a forward
// error bound certifies it (sphere_decides), and asks the in-sphere predicate otherwise, so the
// cavity is the same, bit for bit, with the cache or without.
dffd_status dt_conflict_cavity(dffd_delaunay* dt, const double* p, uint32_t p_index,
                               uint32_t new_vertex, uint32_t seed, uint32_t* n_tets,
                               uint32_t* n_faces, const double* spheres);

// Clears every vertex tag and restarts the epochs (when they are about to wrap).
void dt_reset_tags(dffd_delaunay* dt);

// Clears the marks a cavity search left (the insertion clears them itself when it fills the
// cavity; a query that only reads the cavity must call this).
void dt_clear_cavity_marks(dffd_delaunay* dt, uint32_t n_tets, uint32_t n_faces);

}  // namespace dffd

#endif

// dffd: the closest-point hierarchy's build and refit (see include/dffd/closest.h).
//
// Hierarchy: a 4-wide BVH (the node shape of Wald, Benthin & Boulos, "Getting rid of packets",
// 2008), one triangle per leaf slot, over the triangles in Morton order of their box centres (a
// linear BVH: Lauterbach et al. 2009, Karras 2012): each node splits its range of the order
// twice where the codes first differ in their highest bit (the octree's midpoint split), so the
// depth is at most 30 and the build is a radix sort plus bisections; nodes are allocated
// breadth first, so the build needs no stack, and their boxes are filled bottom up. (A binned
// SAH build gave trees visited about 15% less by the head's queries but took 6 times as long as
// this whole build, more than the queries of one fit iteration gain.) The query is depth first,
// nearest child first, with the hint's distance as the first bound (branch and bound, as in
// Ericson 6.4 / 9.5 for distance queries). Child boxes are stored as floats rounded outward
// (half the memory traffic of doubles) and widened exactly to double.
#include "closest_internal.h"

#include <string.h>

#include "object.h"

#include "spatial_sort.h"
#include "tasks.h"

namespace {

using namespace dffd::closest_detail;

bool limits_valid(const dffd_closest_limits* l) {
    return l && l->max_vertices >= 1 && l->max_vertices <= kMaxCount && l->max_triangles >= 1 &&
           l->max_triangles <= kMaxCount;
}

// Every internal node has at least two children, so a tree of n triangles has at most n - 1
// internal nodes (and the root, for n = 1). Nodes are 128 bytes, kept on 64-byte boundaries.
size_t node_capacity(uint32_t n) { return n > 1 ? (size_t)n - 1 : 1; }
constexpr size_t kNodeAlign = 64;

// Carves the arrays (object.h): the nodes first, on a 64-byte boundary inside their block.
dffd_status layout(dffd_closest* c, dffd_arena* a, const dffd_closest_limits* l) {
    if (!limits_valid(l)) return DFFD_ERR_INVALID_ARGUMENT;
    const size_t nt = l->max_triangles;
    unsigned char* block = nullptr;
    dffd::Carver carve(a);
    carve(block, sizeof(dffd_closest_node) * node_capacity(l->max_triangles) + kNodeAlign - 16, 16);
    c->nodes = (dffd_closest_node*)(void*)(((uintptr_t)block + (kNodeAlign - 1)) & ~(uintptr_t)(kNodeAlign - 1));
    carve(c->tri_cache, 9 * nt, 16);
    carve(c->tri_plane, 4 * nt, 16);
    carve(c->order, nt, 16);
    carve(c->leaf_of, nt, 16);
    carve(c->scratch, 3 * nt, 16);
    return carve.status;
}

// Splits the sorted range code[0, n), n >= 2, where its codes first differ in the highest bit
// (the octree's midpoint split, found by bisection); a range of equal codes splits in the
// middle. Each split lengthens the range's common code prefix or halves a range of equal
// codes, so a binary split depth is at most 30 + 31 and the 4-wide depth at most 30.
uint32_t morton_split(const uint32_t* code, uint32_t n) {
    const uint32_t x = code[0] ^ code[n - 1];
    if (x == 0) return (n + 1) / 2;
    const uint32_t bit = 1u << (31 - __builtin_clz(x));
    // The first code with the bit (code[n - 1] has it, code[0] not): a branch-free lower bound.
    uint32_t base = 0, len = n;
    while (len > 1) {
        const uint32_t half = len / 2;
        base = (code[base + half] & bit) ? base : base + half;
        len -= half;
    }
    return base + ((code[base] & bit) ? 0u : 1u);
}

// Slot k of nd gets the box [lo, hi] rounded outward to float (the query computes with the
// float bounds widened to double: a larger box, so the pruning argument still holds). Rounding
// outward is monotone, so the union of rounded boxes is the rounded union: parents are built
// from their children's float boxes without loss.
// Branch free (which way a coordinate rounds is a coin toss, and the build's boxes are 24
// roundings a node): the step is selected with masks.
inline float float_below(double x) {  // the largest float <= x (x finite)
    const float f = (float)x;
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    const uint32_t zero = (uint32_t)0 - (uint32_t)((u & 0x7fffffffu) == 0);  // all ones for +-0
    const uint32_t down = (0x80000001u & zero) | ((u + 2u * (u >> 31) - 1u) & ~zero);
    const uint32_t move = (uint32_t)0 - (uint32_t)((double)f > x);
    u = (down & move) | (u & ~move);
    float r;
    memcpy(&r, &u, sizeof r);
    return r;
}

inline float float_above(double x) {  // the smallest float >= x (x finite)
    const float f = (float)x;
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    const uint32_t zero = (uint32_t)0 - (uint32_t)((u & 0x7fffffffu) == 0);
    const uint32_t up = (0x00000001u & zero) | ((u + 1u - 2u * (u >> 31)) & ~zero);
    const uint32_t move = (uint32_t)0 - (uint32_t)((double)f < x);
    u = (up & move) | (u & ~move);
    float r;
    memcpy(&r, &u, sizeof r);
    return r;
}

void set_slot_box(dffd_closest_node* nd, int k, const double* lo, const double* hi) {
    for (int a = 0; a < 3; ++a) {
        nd->lo[a][k] = float_below(lo[a]);
        nd->hi[a][k] = float_above(hi[a]);
    }
}

// Node i's four slot boxes, from its children's (nodes: their slots must be filled) or the
// triangles in tri_cache.
void fill_node(dffd_closest* c, uint32_t i) {
    dffd_closest_node* nd = c->nodes + i;
    for (uint32_t k = 0; k < 4; ++k) {
        double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};  // unused slots: a defined box, masked out by count
        if (k < nd->count) {
            const uint32_t ch = nd->child[k];
            if (ch & kLeaf) {
                const double* v = c->tri_cache + 9 * (size_t)(ch & ~kLeaf);
                for (int a = 0; a < 3; ++a) {
                    lo[a] = min3(v[a], v[3 + a], v[6 + a]);
                    hi[a] = max3(v[a], v[3 + a], v[6 + a]);
                }
            } else {
                const dffd_closest_node* cn = c->nodes + ch;
                for (int a = 0; a < 3; ++a) {
                    float l = cn->lo[a][0], h = cn->hi[a][0];
                    for (uint32_t j = 1; j < cn->count; ++j) {
                        l = std::min(l, cn->lo[a][j]);
                        h = std::max(h, cn->hi[a][j]);
                    }
                    lo[a] = l;
                    hi[a] = h;
                }
            }
        }
        set_slot_box(nd, (int)k, lo, hi);
    }
}

// The build's and the refit's work that the workers may share: the leaves' vertices and plane
// data (per leaf position, in chunks), then the nodes' boxes level by level from the deepest
// (a node's children are one level deeper), each level in chunks. Every item is computed as
// alone: the same bits however it is split.
constexpr uint32_t kLeafChunk = 512;
constexpr uint32_t kNodeChunk = 64;

struct FillCtx {
    dffd_closest* c;
    const double* xyz;
    const uint32_t* triangles;
    uint32_t n_triangles;
    uint32_t lo, hi;  // the current level's nodes
};

void leaves_task(void* ctx, uint32_t t, uint32_t) {
    const FillCtx& fc = *(const FillCtx*)ctx;
    dffd_closest* c = fc.c;
    const uint32_t end = (t + 1) * kLeafChunk < fc.n_triangles ? (t + 1) * kLeafChunk : fc.n_triangles;
    for (uint32_t p = t * kLeafChunk; p < end; ++p) {
        const uint32_t* v = fc.triangles + 3 * (size_t)c->order[p];
        double* dst = c->tri_cache + 9 * (size_t)p;
        for (int j = 0; j < 3; ++j)
            for (int k = 0; k < 3; ++k) dst[3 * j + k] = fc.xyz[3 * (size_t)v[j] + k];
        plane_of(dst, c->tri_plane + 4 * (size_t)p);
    }
}

void nodes_task(void* ctx, uint32_t t, uint32_t) {
    const FillCtx& fc = *(const FillCtx*)ctx;
    const uint32_t b = fc.lo + t * kNodeChunk;
    const uint32_t e = b + kNodeChunk < fc.hi ? b + kNodeChunk : fc.hi;
    for (uint32_t i = b; i < e; ++i) fill_node(fc.c, i);
}

void fill_leaves(dffd_closest* c, const double* xyz, const uint32_t* triangles, uint32_t nt,
                 const dffd::Workers& workers) {
    FillCtx fc{c, xyz, triangles, nt, 0, 0};
    dffd::run_tasks(workers, (nt + kLeafChunk - 1) / kLeafChunk, leaves_task, &fc);
}

void fill_boxes(dffd_closest* c, const dffd::Workers& workers) {
    FillCtx fc{c, nullptr, nullptr, 0, 0, 0};
    for (uint32_t d = c->max_depth + 1; d-- > 0;) {
        fc.lo = c->level_start[d];
        fc.hi = c->level_start[d + 1];
        dffd::run_tasks(workers, (fc.hi - fc.lo + kNodeChunk - 1) / kNodeChunk, nodes_task, &fc);
    }
}

bool valid_parallel(const dffd_parallel* par) { return !par || par->run; }

// The checks of a build's or refit's mesh: within the limits, every coordinate usable, every
// index in range.
dffd_status check_mesh(const dffd_closest* c, const double* xyz, uint32_t n_vertices, const uint32_t* triangles,
                       uint32_t n_triangles) {
    if (n_vertices > c->limits.max_vertices || n_triangles > c->limits.max_triangles) return DFFD_ERR_CAPACITY;
    for (size_t i = 0; i < 3 * (size_t)n_vertices; ++i)
        if (!coord_ok(xyz[i])) return DFFD_ERR_INVALID_ARGUMENT;
    for (size_t i = 0; i < 3 * (size_t)n_triangles; ++i)
        if (triangles[i] >= n_vertices) return DFFD_ERR_INVALID_ARGUMENT;
    return DFFD_OK;
}

}  // namespace

extern "C" {

size_t dffd_closest_size(const dffd_closest_limits* limits) {
    return dffd::measure<dffd_closest>(limits, layout);
}

dffd_status dffd_closest_init(dffd_closest* c, dffd_arena* arena, const dffd_closest_limits* limits) {
    return dffd::init(c, arena, limits, layout);
}

dffd_status dffd_closest_build(dffd_closest* c, const double* xyz, uint32_t n_vertices,
                               const uint32_t* triangles, uint32_t n_triangles) {
    return dffd_closest_build_parallel(c, xyz, n_vertices, triangles, n_triangles, nullptr, 1);
}

dffd_status dffd_closest_build_parallel(dffd_closest* c, const double* xyz, uint32_t n_vertices,
                                        const uint32_t* triangles, uint32_t n_triangles,
                                        const dffd_parallel* par, uint32_t max_workers) {
    if (!c || !valid_parallel(par)) return DFFD_ERR_INVALID_ARGUMENT;
    DFFD_REQUIRE_INIT(c);
    c->built = 0;
    c->n_nodes = 0;
    c->n_triangles = 0;
    c->max_depth = 0;
    if (!xyz || !triangles || n_triangles == 0) return DFFD_ERR_INVALID_ARGUMENT;
    const dffd_status st = check_mesh(c, xyz, n_vertices, triangles, n_triangles);
    if (st != DFFD_OK) return st;

    // Morton order of the box centres (the leaf order).
    uint32_t* code = c->scratch;
    uint32_t* code2 = c->scratch + n_triangles;
    uint32_t* order2 = c->scratch + 2 * (size_t)n_triangles;
    double cmin[3] = {INFINITY, INFINITY, INFINITY}, cmax[3] = {-INFINITY, -INFINITY, -INFINITY};
    double* centre = c->tri_cache;  // 3 per triangle, until the cache is filled
    for (uint32_t t = 0; t < n_triangles; ++t) {
        const uint32_t* v = triangles + 3 * (size_t)t;
        const double* a = xyz + 3 * (size_t)v[0];
        const double* b = xyz + 3 * (size_t)v[1];
        const double* cc = xyz + 3 * (size_t)v[2];
        for (int k = 0; k < 3; ++k) {
            const double m = min3(a[k], b[k], cc[k]) + max3(a[k], b[k], cc[k]);
            centre[3 * (size_t)t + k] = m;
            cmin[k] = std::min(cmin[k], m);
            cmax[k] = std::max(cmax[k], m);
        }
    }
    const double extent = max3(cmax[0] - cmin[0], cmax[1] - cmin[1], cmax[2] - cmin[2]);
    const double scale = extent > 0.0 ? 1024.0 / extent : 0.0;
    for (uint32_t t = 0; t < n_triangles; ++t) {
        code[t] = morton_code(centre + 3 * (size_t)t, cmin, scale);
        c->order[t] = t;
    }
    dffd::radix_sort_30(code, c->order, code2, order2, n_triangles);  // codes below 2^30
    for (int k = 0; k < 3; ++k) c->morton_origin[k] = cmin[k];
    c->morton_scale = scale;
    for (uint32_t p = 0; p < n_triangles; ++p) c->leaf_of[c->order[p]] = p;
    fill_leaves(c, xyz, triangles, n_triangles, dffd::workers_of(par, max_workers));

    // Topology, breadth first: node i's children get the next free indices and the loop reaches
    // them in turn, so the node array is its own queue (no build stack); a level ends where the
    // nodes created by the previous one end.
    const size_t cap = node_capacity(c->limits.max_triangles);
    dffd_closest_node* root = c->nodes;
    memset(root, 0, sizeof *root);
    root->n_tris = n_triangles;
    uint32_t n_nodes = 1, depth = 0, level_end = 1;
    c->level_start[0] = 0;
    for (uint32_t i = 0; i < n_nodes; ++i) {
        if (i == level_end) {
            ++depth;
            c->level_start[depth] = i;  // level depth - 1 ended here
            level_end = n_nodes;
        }
        dffd_closest_node* nd = c->nodes + i;
        const uint32_t b = nd->first, n = nd->n_tris;
        uint32_t rb[4], rn[4], nr = 0;
        if (n == 1) {  // only a one-triangle root
            rb[0] = b;
            rn[0] = 1;
            nr = 1;
        } else {
            const uint32_t m = morton_split(code + b, n);
            const uint32_t half_b[2] = {b, b + m}, half_n[2] = {m, n - m};
            for (int h = 0; h < 2; ++h) {
                if (half_n[h] == 1) {
                    rb[nr] = half_b[h];
                    rn[nr++] = 1;
                } else {
                    const uint32_t m2 = morton_split(code + half_b[h], half_n[h]);
                    rb[nr] = half_b[h];
                    rn[nr++] = m2;
                    rb[nr] = half_b[h] + m2;
                    rn[nr++] = half_n[h] - m2;
                }
            }
        }
        nd->count = nr;
        nd->leaf_mask = 0;
        for (uint32_t k = 0; k < 4; ++k) {
            if (k >= nr) {
                nd->child[k] = 0;
            } else if (rn[k] == 1) {
                nd->child[k] = kLeaf | rb[k];
                nd->leaf_mask |= 1u << k;
            } else {
                if (n_nodes >= cap || depth + 1 > kMaxDepth) return DFFD_ERR_CAPACITY;  // cannot happen
                dffd_closest_node* ch = c->nodes + n_nodes;
                ch->first = rb[k];
                ch->n_tris = rn[k];
                nd->child[k] = n_nodes++;
            }
        }
    }

    c->level_start[depth + 1] = n_nodes;
    c->max_depth = depth;
    fill_boxes(c, dffd::workers_of(par, max_workers));
    c->n_nodes = n_nodes;
    c->n_triangles = n_triangles;
    c->built = 1;
    return DFFD_OK;
}

dffd_status dffd_closest_refit(dffd_closest* c, const double* xyz, uint32_t n_vertices,
                               const uint32_t* triangles, uint32_t n_triangles) {
    return dffd_closest_refit_parallel(c, xyz, n_vertices, triangles, n_triangles, nullptr, 1);
}

dffd_status dffd_closest_refit_parallel(dffd_closest* c, const double* xyz, uint32_t n_vertices,
                                        const uint32_t* triangles, uint32_t n_triangles,
                                        const dffd_parallel* par, uint32_t max_workers) {
    if (!c || !valid_parallel(par)) return DFFD_ERR_INVALID_ARGUMENT;
    DFFD_REQUIRE_INIT(c);
    if (!c->built) return DFFD_ERR_STATE;
    if (!xyz || !triangles || n_triangles != c->n_triangles) return DFFD_ERR_INVALID_ARGUMENT;
    const dffd_status st = check_mesh(c, xyz, n_vertices, triangles, n_triangles);
    if (st != DFFD_OK) return st;
    fill_leaves(c, xyz, triangles, n_triangles, dffd::workers_of(par, max_workers));
    fill_boxes(c, dffd::workers_of(par, max_workers));
    return DFFD_OK;
}

}  // extern "C"

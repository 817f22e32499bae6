// dffd: quadric-error-metric edge collapse for control meshes (see include/dffd/simplify.h): the
// public calls, the input checks and the collapse loop; src/simplify/simplify_internal.h has the
// method and lists the module's other sources.
#include "dffd/simplify.h"
#include "dffd/detmath.h"
#include "error.h"
#include "object.h"
#include "simplify_internal.h"

#include <math.h>
#include <string.h>

namespace {

using namespace dffd::simplify_detail;

inline uint32_t heap_capacity_for(uint32_t max_triangles) {
    return 3 * max_triangles + 16;
}

bool limits_valid(const dffd_simplify_limits* l) {
    return l && l->max_vertices >= 1 && l->max_vertices <= kMaxVertices && l->max_triangles >= 1 &&
           l->max_triangles <= kMaxTriangles;
}

// Carves every array in a fixed order (object.h); on a measuring arena nothing is written.
dffd_status layout(dffd_simplify* s, dffd_arena* a, const dffd_simplify_limits* l) {
    if (!limits_valid(l)) return DFFD_ERR_INVALID_ARGUMENT;
    const size_t nv = l->max_vertices, nt = l->max_triangles;
    dffd::Carver carve(a);
    carve(s->pos, 3 * nv, alignof(double));
    carve(s->quadric, kQ * nv, alignof(double));
    carve(s->out_xyz, 3 * nv, alignof(double));
    carve(s->out_error, nv, alignof(double));
    carve(s->heap, heap_capacity_for(l->max_triangles), alignof(Cand));
    carve(s->version, nv, alignof(uint32_t));
    carve(s->origin, nv, alignof(uint32_t));
    carve(s->head, nv, alignof(uint32_t));
    carve(s->mark, nv, alignof(uint32_t));
    carve(s->mark2, nv, alignof(uint32_t));
    carve(s->list, nv, alignof(uint32_t));
    carve(s->out_source, nv, alignof(uint32_t));
    carve(s->tri, 3 * nt, alignof(uint32_t));
    carve(s->corner_next, 3 * nt, alignof(uint32_t));
    carve(s->out_tri, 3 * nt, alignof(uint32_t));
    carve(s->fmark, nt, alignof(uint32_t));
    carve(s->vflags, nv, alignof(uint8_t));
    carve(s->falive, nt, alignof(uint8_t));
    s->heap_capacity = heap_capacity_for(l->max_triangles);
    return carve.status;
}

// ---------------------------------------------------------------------------------------------
// Input checks.

// Every edge in at most two triangles; every vertex link one fan (a closed fan, or an open one
// whose ends are the only two boundary neighbours); no two triangles on the same vertices.
// Marks the boundary vertices. mark2 holds, per one-ring vertex, the triangles of the edge.
dffd_status check_manifold(dffd_simplify* s, dffd_error* err) {
    uint32_t* count = s->mark2;
    for (uint32_t a = 0; a < s->n_vertices; ++a) {
        if (!(s->vflags[a] & kAlive)) continue;
        const uint32_t st = vertex_stamp(s);
        uint32_t degree = 0;
        for (uint32_t c = s->head[a]; c != kNone; c = s->corner_next[c]) {
            ++degree;
            const uint32_t ws[2] = {s->tri[next_corner(c)], s->tri[prev_corner(c)]};
            for (uint32_t w : ws) {
                if (s->mark[w] != st) {
                    s->mark[w] = st;
                    count[w] = 0;
                }
                count[w]++;
            }
        }
        uint32_t boundary_nb = 0, start = s->head[a], start_in = s->tri[next_corner(s->head[a])];
        for (uint32_t c = s->head[a]; c != kNone; c = s->corner_next[c]) {
            const uint32_t ws[2] = {s->tri[next_corner(c)], s->tri[prev_corner(c)]};
            for (uint32_t w : ws) {
                if (s->mark[w] != st) continue;
                s->mark[w] = st + 1;  // once per neighbour
                if (count[w] > 2)
                    return dffd::fail(err, DFFD_ERR_DEGENERATE, "non-manifold edge", DFFD_ITEM_VERTEX,
                                      a < w ? a : w, DFFD_ITEM_VERTEX, a < w ? w : a);
                if (count[w] == 1) {
                    if (boundary_nb == 0) {
                        start = c;
                        start_in = w;
                    }
                    ++boundary_nb;
                }
            }
        }
        if (boundary_nb != 0 && boundary_nb != 2)
            return dffd::fail(err, DFFD_ERR_DEGENERATE, "non-manifold vertex", DFFD_ITEM_VERTEX, a);
        if (boundary_nb) s->vflags[a] |= kBoundary;
        // Walk the fan from start (entered through start_in) and count its triangles.
        const uint32_t fst = face_stamp(s);
        uint32_t visited = 0, c = start, w_in = start_in;
        for (;;) {
            s->fmark[c / 3] = fst;
            ++visited;
            const uint32_t w_out = third(s, c, w_in);
            if (count[w_out] == 1) break;  // the other end of an open fan
            uint32_t g = kNone;
            for (uint32_t c2 = s->head[a]; c2 != kNone; c2 = s->corner_next[c2])
                if (c2 != c && corner_sees(s, c2, w_out)) {
                    g = c2;
                    break;
                }
            if (g == kNone || s->fmark[g / 3] == fst) break;  // closed fan
            if (third(s, g, w_out) == w_in)
                return dffd::fail(err, DFFD_ERR_DEGENERATE, "duplicate triangle", DFFD_ITEM_TRIANGLE, c / 3,
                                  DFFD_ITEM_TRIANGLE, g / 3);
            c = g;
            w_in = w_out;
        }
        if (visited != degree)
            return dffd::fail(err, DFFD_ERR_DEGENERATE, "non-manifold vertex", DFFD_ITEM_VERTEX, a);
    }
    return DFFD_OK;
}

// The option out of range, named (NULL: all are valid).
const char* bad_option(const dffd_simplify_options* o) {
    if (!(o->min_angle_deg >= 0.0 && o->min_angle_deg <= 50.0)) return "min_angle_deg not in [0, 50]";
    if (!(o->max_normal_turn_deg > 0.0 && o->max_normal_turn_deg <= 180.0))
        return "max_normal_turn_deg not in (0, 180]";
    if (!(o->boundary_weight >= 0.0 && o->boundary_weight <= 1e12)) return "boundary_weight not in [0, 1e12]";
    if (!(o->endpoints_only == 0 || o->endpoints_only == 1)) return "endpoints_only not 0 or 1";
    return nullptr;
}

// Planes of the triangles (area-weighted) and of the boundary edges (perpendicular to their
// triangle through the edge, weighted boundary_weight |e|^2: an area, like the triangle weights).
void init_quadrics(dffd_simplify* s, double boundary_weight) {
    memset(s->quadric, 0, sizeof(double) * kQ * s->n_vertices);
    for (uint32_t t = 0; t < s->n_triangles; ++t) {
        const uint32_t* v = s->tri + 3 * (size_t)t;
        double n[3];
        tri_normal(P(s, v[0]), P(s, v[1]), P(s, v[2]), n);
        const double len = sqrt(dot3(n, n));
        if (!(len > 0.0)) continue;
        const double u[3] = {n[0] / len, n[1] / len, n[2] / len};
        const double d = -dot3(u, P(s, v[0]));
        for (int k = 0; k < 3; ++k) q_add_plane(Qv(s, v[k]), u, d, 0.5 * len);
        if (boundary_weight <= 0.0) continue;
        for (int k = 0; k < 3; ++k) {
            const uint32_t i = v[k], j = v[(k + 1) % 3];
            if (!((s->vflags[i] & kBoundary) && (s->vflags[j] & kBoundary))) continue;
            if (edge_triangles(s, i, j) != 1) continue;
            double e[3], m[3];
            sub3(P(s, j), P(s, i), e);
            cross3(e, u, m);
            const double ml = sqrt(dot3(m, m));
            if (!(ml > 0.0)) continue;
            for (int r = 0; r < 3; ++r) m[r] /= ml;
            const double md = -dot3(m, P(s, i));
            const double w = boundary_weight * dot3(e, e);
            q_add_plane(Qv(s, i), m, md, w);
            q_add_plane(Qv(s, j), m, md, w);
        }
    }
}

}  // namespace

extern "C" {

void dffd_simplify_options_default(dffd_simplify_options* o) {
    o->target_vertices = 0;
    o->min_angle_deg = 15.0;
    o->max_normal_turn_deg = 90.0;
    o->boundary_weight = 100.0;
    o->endpoints_only = 0;
}

size_t dffd_simplify_size(const dffd_simplify_limits* limits) {
    return dffd::measure<dffd_simplify>(limits, layout);
}

dffd_status dffd_simplify_init(dffd_simplify* s, dffd_arena* arena, const dffd_simplify_limits* limits) {
    return dffd::init(s, arena, limits, layout);
}

}  // extern "C"

namespace {

dffd_status run(dffd_simplify* s, const double* xyz, uint32_t n_vertices, const uint32_t* tri, uint32_t n_triangles,
                const dffd_simplify_options* options, dffd_error* err) {
    if (!s) return dffd::fail(err, DFFD_ERR_INVALID_ARGUMENT, "null pointer");
    DFFD_REQUIRE_INIT(s);
    memset(&s->report, 0, sizeof s->report);
    s->n_out_vertices = s->n_out_triangles = 0;
    if (!xyz || !tri || !options) return dffd::fail(err, DFFD_ERR_INVALID_ARGUMENT, "null pointer");
    if (n_vertices == 0 || n_triangles == 0) return dffd::fail(err, DFFD_ERR_INVALID_ARGUMENT, "empty mesh");
    if (n_vertices > s->limits.max_vertices || n_triangles > s->limits.max_triangles)
        return dffd::fail(err, DFFD_ERR_CAPACITY, "mesh larger than the limits");
    if (const char* why = bad_option(options)) return dffd::fail(err, DFFD_ERR_INVALID_ARGUMENT, why);
    for (uint32_t v = 0; v < n_vertices; ++v)
        for (int k = 0; k < 3; ++k)
            if (!isfinite(xyz[3 * (size_t)v + k]))
                return dffd::fail(err, DFFD_ERR_INVALID_ARGUMENT, "non-finite vertex coordinate", DFFD_ITEM_VERTEX, v);
    memset(s->vflags, 0, n_vertices);
    for (uint32_t t = 0; t < n_triangles; ++t) {
        const uint32_t* v = tri + 3 * (size_t)t;
        for (int k = 0; k < 3; ++k) {
            if (v[k] >= n_vertices)
                return dffd::fail(err, DFFD_ERR_INVALID_ARGUMENT, "vertex index out of range", DFFD_ITEM_TRIANGLE, t,
                                  DFFD_ITEM_VALUE, v[k]);
            s->vflags[v[k]] = kAlive;
        }
    }
    uint32_t n_used = 0;
    for (uint32_t v = 0; v < n_vertices; ++v) n_used += s->vflags[v] ? 1u : 0u;
    if (options->target_vertices < 4 || options->target_vertices >= n_used)
        return dffd::fail(err, DFFD_ERR_INVALID_ARGUMENT, "target vertex count out of range", DFFD_ITEM_VALUE,
                          options->target_vertices, DFFD_ITEM_COUNT, n_used);
    for (uint32_t t = 0; t < n_triangles; ++t) {
        const uint32_t* v = tri + 3 * (size_t)t;
        if (v[0] == v[1] || v[1] == v[2] || v[2] == v[0])
            return dffd::fail(err, DFFD_ERR_DEGENERATE, "triangle with a repeated vertex", DFFD_ITEM_TRIANGLE, t);
    }
    s->n_vertices = n_vertices;
    s->n_triangles = n_triangles;
    s->options = *options;

    // Internal coordinates: centred on the box of the used vertices, divided by a power of two
    // at least the box diagonal (exact scaling), so thresholds and costs are unit-free.
    double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
    bool first = true;
    for (uint32_t v = 0; v < n_vertices; ++v) {
        if (!s->vflags[v]) continue;
        for (int k = 0; k < 3; ++k) {
            const double x = xyz[3 * (size_t)v + k];
            if (first || x < lo[k]) lo[k] = x;
            if (first || x > hi[k]) hi[k] = x;
        }
        first = false;
    }
    double diag2 = 0.0;
    for (int k = 0; k < 3; ++k) {
        s->centre[k] = 0.5 * lo[k] + 0.5 * hi[k];
        diag2 += (hi[k] - lo[k]) * (hi[k] - lo[k]);
    }
    const double diag = sqrt(diag2);
    int e2 = 0;
    if (diag > 0.0 && isfinite(diag)) frexp(diag, &e2);
    s->scale = ldexp(1.0, e2);
    const double inv = 1.0 / s->scale;
    for (uint32_t v = 0; v < n_vertices; ++v)
        for (int k = 0; k < 3; ++k) s->pos[3 * (size_t)v + k] = (xyz[3 * (size_t)v + k] - s->centre[k]) * inv;

    // Corner lists, stamps, versions (kNone marks a vertex no triangle uses).
    memcpy(s->tri, tri, sizeof(uint32_t) * 3 * (size_t)n_triangles);
    memset(s->falive, 1, n_triangles);
    memset(s->mark, 0, sizeof(uint32_t) * n_vertices);
    memset(s->mark2, 0, sizeof(uint32_t) * n_vertices);
    memset(s->fmark, 0, sizeof(uint32_t) * n_triangles);
    s->stamp = s->stamp2 = s->fstamp = 0;
    for (uint32_t v = 0; v < n_vertices; ++v) {
        s->head[v] = kNone;
        s->version[v] = s->vflags[v] ? 0u : kNone;
        s->origin[v] = v;
    }
    for (uint32_t c = 3 * n_triangles; c-- > 0;) {
        s->corner_next[c] = s->head[s->tri[c]];
        s->head[s->tri[c]] = c;
    }
    dffd_status st = check_manifold(s, err);
    if (st != DFFD_OK) return st;
    memset(s->mark2, 0, sizeof(uint32_t) * n_vertices);  // held edge counts, not stamps
    s->stamp2 = 0;

    dffd_simplify_report& rep = s->report;
    rep.vertices_in = n_used;
    rep.triangles_in = n_triangles;
    double sin_in = 1.0;
    for (uint32_t t = 0; t < n_triangles; ++t) {
        const uint32_t* v = s->tri + 3 * (size_t)t;
        const double sn = sin_min_angle(P(s, v[0]), P(s, v[1]), P(s, v[2]));
        if (sn < sin_in) sin_in = sn;
    }
    rep.min_angle_in_deg = dffd_asin(sin_in) * (180.0 / kPi);
    init_quadrics(s, options->boundary_weight);

    // Every edge once, from its lower vertex.
    s->heap_size = 0;
    for (uint32_t a = 0; a < n_vertices; ++a) {
        if (!s->vflags[a]) continue;
        const uint32_t seen = vertex_stamp2(s);
        for (uint32_t c = s->head[a]; c != kNone; c = s->corner_next[c]) {
            const uint32_t ws[2] = {s->tri[next_corner(c)], s->tri[prev_corner(c)]};
            for (uint32_t w : ws) {
                if (w < a || s->mark2[w] == seen) continue;
                s->mark2[w] = seen;
                if (!push_edge(s, a, w)) return DFFD_ERR_CAPACITY;  // cannot happen: 3 T + 16 slots
            }
        }
    }

    const double cos_turn = dffd_cos(options->max_normal_turn_deg * (kPi / 180.0));
    const double sin_bound = dffd_sin(options->min_angle_deg * (kPi / 180.0));
    uint32_t alive = n_used;
    rep.outcome = DFFD_SIMPLIFY_REACHED_TARGET;
    while (alive > options->target_vertices) {
        if (s->heap_size == 0) {
            rep.outcome = DFFD_SIMPLIFY_STUCK;
            break;
        }
        const Cand e = heap_pop(s);
        if (!cand_valid(s, e)) {
            rep.stale_pops++;
            continue;
        }
        if (!link_condition(s, e.a, e.b)) {
            rep.rejected_topology++;
            continue;
        }
        Placements pl;
        placements(s, e.a, e.b, s->options.endpoints_only != 0, pl);
        int pick = -1;
        for (int i = 0; i < pl.n && pick < 0; ++i) {
            const Verdict v = geometry(s, e.a, e.b, pl.p[i], cos_turn, sin_bound);
            if (v == kLegal)
                pick = i;
            else if (v == kFlip)
                rep.rejected_flip++;
            else
                rep.rejected_shape++;
        }
        if (pick < 0) continue;  // renewed when a neighbour collapses
        // A fallback placement costs more than the key it was queued with: queue it again with
        // its true cost unless it is still the cheapest candidate.
        Cand again = e;
        again.cost = pl.cost[pick];
        if (again.cost > e.cost && s->heap_size > 0 && before(s->heap[0], again)) {
            heap_push(s, again);  // the pop freed a slot
            rep.deferred++;
            continue;
        }
        if (!collapse(s, e.a, e.b, pl.p[pick], pl.kind[pick])) return DFFD_ERR_CAPACITY;  // cannot happen
        rep.collapses++;
        --alive;
    }
    write_output(s, xyz);
    return DFFD_OK;
}

}  // namespace

extern "C" dffd_status dffd_simplify_run(dffd_simplify* s, const double* xyz, uint32_t n_vertices,
                                         const uint32_t* tri, uint32_t n_triangles,
                                         const dffd_simplify_options* options, dffd_error* err) {
    dffd::error_clear(err);
    return dffd::error_finish(err, run(s, xyz, n_vertices, tri, n_triangles, options, err));
}

// dffd: DFFD freeze and deform (see include/dffd/dffd.h).
#include "dffd/dffd.h"

#include "deform.h"
#include "error.h"
#include "object.h"

#include <math.h>
#include <string.h>

namespace {

constexpr uint32_t kCorners = 8;

bool limits_valid(const dffd_binding_limits* l) {
    return l && l->max_vertices >= 1 && l->max_controls >= 4 && l->max_entries >= 1 &&
           l->max_vertices < (1u << 30) && l->max_controls < (1u << 30) &&
           l->max_triangles < (1u << 30);
}

// Carves the arrays (object.h); an initialised binding is empty (its one row start 0).
dffd_status layout(dffd_binding* b, dffd_arena* a, const dffd_binding_limits* l) {
    if (!limits_valid(l)) return DFFD_ERR_INVALID_ARGUMENT;
    dffd::Carver carve(a);
    carve(b->row_start, (size_t)l->max_vertices + 1, 4);
    carve(b->col, l->max_entries, 4);
    carve(b->weight, l->max_entries, 8);
    carve(b->rest, 3 * (size_t)l->max_vertices, 8);
    carve(b->control_rest, 3 * (size_t)l->max_controls, 8);
    carve(b->triangles, 3 * (size_t)l->max_triangles, 4);
    if (carve.status == DFFD_OK && !a->measuring) b->row_start[0] = 0;
    return carve.status;
}

bool all_finite(const double* x, size_t n) {
    for (size_t i = 0; i < n; ++i)
        if (!isfinite(x[i])) return false;
    return true;
}

void clear(dffd_binding* b) {
    b->n_vertices = b->n_controls = b->n_mesh_controls = b->n_entries = b->n_triangles = 0;
    b->flags = 0;
    b->box_scale = 0.0;
    b->n_levels = 0;
    if (b->row_start) b->row_start[0] = 0;
}

// What a Sibson query's status means for the model vertex it was asked for.
const char* vertex_failure(dffd_status st) {
    switch (st) {
        case DFFD_ERR_OUTSIDE: return "vertex outside the control points' convex hull";
        case DFFD_ERR_CAPACITY: return "the binding's entries or the Sibson limits are too small for a vertex";
        case DFFD_ERR_NUMERIC: return "the Sibson coordinates of a vertex cannot be computed accurately";
        default: return dffd_status_str(st);
    }
}

dffd_status freeze(dffd_binding* b, dffd_sibson* s, const double* model, uint32_t n,
                   const uint32_t* triangles, uint32_t n_triangles, const double* controls, uint32_t m,
                   const dffd_freeze_options* options, dffd_error* err) {
    if (!b || !s || (!model && n) || (!controls && m) || (!triangles && n_triangles))
        return dffd::fail(err, DFFD_ERR_INVALID_ARGUMENT, "null pointer");
    DFFD_REQUIRE_INIT(b);
    DFFD_REQUIRE_INIT(s);
    clear(b);
    dffd_freeze_options defaults;
    dffd_freeze_options_default(&defaults);
    const dffd_freeze_options* o = options ? options : &defaults;
    if (!(o->box_scale > 1.0) || !isfinite(o->box_scale))
        return dffd::fail(err, DFFD_ERR_INVALID_ARGUMENT, "box_scale not a finite number above 1");
    if (n == 0) return dffd::fail(err, DFFD_ERR_INVALID_ARGUMENT, "no model vertices");
    for (uint32_t k = 0; k < n; ++k)
        if (!all_finite(model + 3 * (size_t)k, 3))
            return dffd::fail(err, DFFD_ERR_INVALID_ARGUMENT, "non-finite vertex coordinate", DFFD_ITEM_VERTEX, k);
    for (uint32_t i = 0; i < m; ++i)
        if (!all_finite(controls + 3 * (size_t)i, 3))
            return dffd::fail(err, DFFD_ERR_INVALID_ARGUMENT, "non-finite control point coordinate",
                              DFFD_ITEM_POINT, i);
    for (size_t i = 0; i < 3 * (size_t)n_triangles; ++i)
        if (triangles[i] >= n)
            return dffd::fail(err, DFFD_ERR_INVALID_ARGUMENT, "vertex index out of range", DFFD_ITEM_TRIANGLE,
                              i / 3, DFFD_ITEM_VALUE, triangles[i]);
    const uint32_t corners = o->add_corners ? kCorners : 0;
    if (n > b->limits.max_vertices || (uint64_t)m + corners > b->limits.max_controls ||
        n_triangles > b->limits.max_triangles)
        return dffd::fail(err, DFFD_ERR_CAPACITY, "more vertices, control points or triangles than the binding's limits");

    const uint32_t nc = m + corners;
    memcpy(b->control_rest, controls, sizeof(double) * 3 * (size_t)m);
    if (corners) {
        // The box of model and controls, scaled about its centre. An axis much thinner than the
        // others is widened to a tenth of the largest half-extent, so the corners never span a
        // flat box (whose slivers would ruin the coordinates' precision).
        double lo[3], hi[3];
        for (int k = 0; k < 3; ++k) lo[k] = hi[k] = model[k];
        for (size_t i = 0; i < (size_t)n + m; ++i) {
            const double* p = i < n ? model + 3 * i : controls + 3 * (i - n);
            for (int k = 0; k < 3; ++k) {
                if (p[k] < lo[k]) lo[k] = p[k];
                if (p[k] > hi[k]) hi[k] = p[k];
            }
        }
        double c[3], h[3], hmax = 0.0;
        for (int k = 0; k < 3; ++k) {
            c[k] = 0.5 * (lo[k] + hi[k]);
            h[k] = 0.5 * (hi[k] - lo[k]);
            if (h[k] > hmax) hmax = h[k];
        }
        if (!(hmax > 0.0))
            return dffd::fail(err, DFFD_ERR_DEGENERATE, "every vertex and control point at the same place");
        for (int k = 0; k < 3; ++k) {
            if (h[k] < 0.1 * hmax) h[k] = 0.1 * hmax;
            h[k] *= o->box_scale;
        }
        for (uint32_t i = 0; i < kCorners; ++i) {
            double* q = b->control_rest + 3 * ((size_t)m + i);
            q[0] = c[0] + ((i & 1u) ? h[0] : -h[0]);
            q[1] = c[1] + ((i & 2u) ? h[1] : -h[1]);
            q[2] = c[2] + ((i & 4u) ? h[2] : -h[2]);
        }
    }
    dffd_status st = dffd_sibson_build(s, b->control_rest, nc);
    if (st == DFFD_ERR_DEGENERATE)
        return dffd::fail(err, st, "the control points span no volume (coplanar, collinear or identical)");
    if (st == DFFD_ERR_CAPACITY) return dffd::fail(err, st, "more control points than the Sibson limits allow");
    if (st == DFFD_ERR_NUMERIC) return dffd::fail(err, st, "a circumcentre of the control points is not finite");
    if (st != DFFD_OK) return st;

    uint32_t entries = 0;
    b->row_start[0] = 0;
    for (uint32_t k = 0; k < n; ++k) {
        const uint32_t room = b->limits.max_entries - entries;
        uint32_t count = 0;
        double volume = 0.0;
        st = dffd_sibson_query(s, model + 3 * (size_t)k, b->col + entries, b->weight + entries,
                               room, &count, &volume);
        if (st != DFFD_OK) {
            clear(b);
            return dffd::fail(err, st, vertex_failure(st), DFFD_ITEM_VERTEX, k);
        }
        entries += count;
        b->row_start[k + 1] = entries;
    }
    memcpy(b->rest, model, sizeof(double) * 3 * (size_t)n);
    if (n_triangles) memcpy(b->triangles, triangles, sizeof(uint32_t) * 3 * (size_t)n_triangles);
    b->n_vertices = n;
    b->n_controls = nc;
    b->n_mesh_controls = m;
    b->n_entries = entries;
    b->n_triangles = n_triangles;
    b->flags = corners ? DFFD_BINDING_CORNERS : 0;
    b->box_scale = corners ? o->box_scale : 0.0;
    b->n_levels = 1;
    b->level_controls[0] = nc;
    b->level_mesh_controls[0] = m;
    return DFFD_OK;
}

}  // namespace

void dffd::deform_rows(const dffd_binding* b, const double* D, uint32_t limit, double scale, double* out) {
    for (uint32_t k = 0; k < b->n_vertices; ++k) {
        double d[3] = {0.0, 0.0, 0.0};
        add_row(b, k, D, limit, d);
        for (int c = 0; c < 3; ++c) {
            const double r = b->rest[3 * (size_t)k + c];
            out[3 * (size_t)k + c] = d[c] == 0.0 ? r : r + scale * d[c];
        }
    }
}

extern "C" {

void dffd_freeze_options_default(dffd_freeze_options* o) {
    o->add_corners = 1;
    o->box_scale = 1.1;
}

size_t dffd_binding_size(const dffd_binding_limits* limits) {
    return dffd::measure<dffd_binding>(limits, layout);
}

dffd_status dffd_binding_init(dffd_binding* b, dffd_arena* arena, const dffd_binding_limits* limits) {
    return dffd::init(b, arena, limits, layout);
}

void dffd_freeze_sibson_limits(dffd_sibson_limits* l, const dffd_binding_limits* binding) {
    dffd_sibson_limits_default(l, binding ? binding->max_controls : 0);
}

dffd_status dffd_freeze(dffd_binding* b, dffd_sibson* s, const double* model, uint32_t n,
                        const uint32_t* triangles, uint32_t n_triangles, const double* controls,
                        uint32_t m, const dffd_freeze_options* options, dffd_error* err) {
    dffd::error_clear(err);
    return dffd::error_finish(err, freeze(b, s, model, n, triangles, n_triangles, controls, m, options, err));
}

dffd_status dffd_deform(const dffd_binding* b, const double* dP, double* out) {
    if (!b || !dP || !out) return DFFD_ERR_INVALID_ARGUMENT;
    DFFD_REQUIRE_INIT(b);
    dffd::deform_rows(b, dP, b->n_controls, 1.0, out);
    return DFFD_OK;
}

dffd_status dffd_deform_point(dffd_sibson* s, const double* dP, const double q[3], double out[3]) {
    if (!s || !dP || !q || !out) return DFFD_ERR_INVALID_ARGUMENT;
    uint32_t count = 0;
    double volume = 0.0;
    const dffd_status st = dffd_sibson_query(s, q, s->out_index, s->out_weight,
                                             s->limits.max_neighbors, &count, &volume);
    if (st != DFFD_OK) return st;
    double d[3] = {0.0, 0.0, 0.0};
    for (uint32_t i = 0; i < count; ++i) {
        const double* p = dP + 3 * (size_t)s->out_index[i];
        d[0] += s->out_weight[i] * p[0];
        d[1] += s->out_weight[i] * p[1];
        d[2] += s->out_weight[i] * p[2];
    }
    for (int c = 0; c < 3; ++c) out[c] = d[c] == 0.0 ? q[c] : q[c] + d[c];
    return DFFD_OK;
}

}  // extern "C"

dffd_status dffd_binding_stack(dffd_binding* out, const dffd_binding* const* levels, uint32_t n_levels,
                               const dffd_binding* like) {
    if (!out || !levels || n_levels == 0 || n_levels > DFFD_BINDING_MAX_LEVELS) return DFFD_ERR_INVALID_ARGUMENT;
    DFFD_REQUIRE_INIT(out);
    uint64_t controls = 0, entries = 0;
    for (uint32_t l = 0; l < n_levels; ++l) {
        const dffd_binding* b = levels[l];
        if (!b) return DFFD_ERR_INVALID_ARGUMENT;
        DFFD_REQUIRE_INIT(b);
        if (b->n_levels > 1 || b->n_vertices == 0 || b->n_vertices != levels[0]->n_vertices)
            return DFFD_ERR_INVALID_ARGUMENT;
        controls += b->n_controls;
        entries += b->n_entries;
    }
    if (like) {
        DFFD_REQUIRE_INIT(like);
        if (like->n_levels != n_levels) return DFFD_ERR_INVALID_ARGUMENT;
        for (uint32_t l = 0; l < n_levels; ++l)
            if (like->level_controls[l] != levels[l]->n_controls) return DFFD_ERR_INVALID_ARGUMENT;
    }
    const dffd_binding* b0 = levels[0];
    const uint32_t n = b0->n_vertices;
    if (n > out->limits.max_vertices || controls > out->limits.max_controls || entries > out->limits.max_entries ||
        b0->n_triangles > out->limits.max_triangles) {
        clear(out);
        return DFFD_ERR_CAPACITY;
    }
    uint32_t e = 0;
    out->row_start[0] = 0;
    for (uint32_t k = 0; k < n; ++k) {
        uint32_t first = 0;
        for (uint32_t l = 0; l < n_levels; ++l) {
            const dffd_binding* b = levels[l];
            for (uint32_t q = b->row_start[k]; q < b->row_start[k + 1]; ++q, ++e) {
                out->col[e] = first + b->col[q];
                out->weight[e] = b->weight[q];
            }
            first += b->n_controls;
        }
        out->row_start[k + 1] = e;
    }
    uint32_t first = 0;
    for (uint32_t l = 0; l < n_levels; ++l) {
        const dffd_binding* b = levels[l];
        memcpy(out->control_rest + 3 * (size_t)first, b->control_rest, sizeof(double) * 3 * (size_t)b->n_controls);
        out->level_controls[l] = b->n_controls;
        out->level_mesh_controls[l] = like ? like->level_mesh_controls[l] : b->n_mesh_controls;
        first += b->n_controls;
    }
    for (uint32_t l = n_levels; l < DFFD_BINDING_MAX_LEVELS; ++l) out->level_controls[l] = out->level_mesh_controls[l] = 0;
    memcpy(out->rest, b0->rest, sizeof(double) * 3 * (size_t)n);
    if (b0->n_triangles) memcpy(out->triangles, b0->triangles, sizeof(uint32_t) * 3 * (size_t)b0->n_triangles);
    out->n_vertices = n;
    out->n_controls = first;
    out->n_mesh_controls = out->level_mesh_controls[0];
    out->n_entries = e;
    out->n_triangles = b0->n_triangles;
    out->flags = like ? like->flags : b0->flags;
    out->box_scale = like ? like->box_scale : b0->box_scale;
    out->n_levels = n_levels;
    return DFFD_OK;
}

// Embree 3's point query as bench_closest's peer (embree_closest.h).
#include "embree_closest.h"

#include <embree3/rtcore.h>

#include <cmath>
#include <limits>
#include <vector>

namespace bench {

struct EmbreeScene {
    RTCDevice device = nullptr;
    RTCScene scene = nullptr;
    std::vector<float> xyz;         // the vertices, float (what Embree's buffer holds)
    std::vector<uint32_t> tri;
};

namespace {

struct Closest {
    const EmbreeScene* s;
    uint32_t triangle;
    float dist2;
};

inline float dot3(const float* a, const float* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// Squared distance from p to triangle (a, b, c), by the Voronoi regions of the triangle's
// features (Ericson, Real-Time Collision Detection, 5.1.5), in float.
float point_triangle2(const float* p, const float* a, const float* b, const float* c) {
    const float ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const float ac[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const float ap[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
    auto d2 = [p](const float q[3]) {
        const float d[3] = {p[0] - q[0], p[1] - q[1], p[2] - q[2]};
        return dot3(d, d);
    };
    const float d1 = dot3(ab, ap), d2v = dot3(ac, ap);
    if (d1 <= 0 && d2v <= 0) return d2(a);
    const float bp[3] = {p[0] - b[0], p[1] - b[1], p[2] - b[2]};
    const float d3 = dot3(ab, bp), d4 = dot3(ac, bp);
    if (d3 >= 0 && d4 <= d3) return d2(b);
    const float vc = d1 * d4 - d3 * d2v;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) {
        const float v = d1 / (d1 - d3);
        const float q[3] = {a[0] + v * ab[0], a[1] + v * ab[1], a[2] + v * ab[2]};
        return d2(q);
    }
    const float cp[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
    const float d5 = dot3(ab, cp), d6 = dot3(ac, cp);
    if (d6 >= 0 && d5 <= d6) return d2(c);
    const float vb = d5 * d2v - d1 * d6;
    if (vb <= 0 && d2v >= 0 && d6 <= 0) {
        const float w = d2v / (d2v - d6);
        const float q[3] = {a[0] + w * ac[0], a[1] + w * ac[1], a[2] + w * ac[2]};
        return d2(q);
    }
    const float va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
        const float w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        const float q[3] = {b[0] + w * (c[0] - b[0]), b[1] + w * (c[1] - b[1]), b[2] + w * (c[2] - b[2])};
        return d2(q);
    }
    const float denom = 1.0f / (va + vb + vc);
    const float v = vb * denom, w = vc * denom;
    const float q[3] = {a[0] + ab[0] * v + ac[0] * w, a[1] + ab[1] * v + ac[1] * w, a[2] + ab[2] * v + ac[2] * w};
    return d2(q);
}

bool on_triangle(RTCPointQueryFunctionArguments* args) {
    Closest* c = (Closest*)args->userPtr;
    const uint32_t t = args->primID;
    const uint32_t* v = &c->s->tri[3 * (size_t)t];
    const float p[3] = {args->query->x, args->query->y, args->query->z};
    const float d2 = point_triangle2(p, &c->s->xyz[3 * (size_t)v[0]], &c->s->xyz[3 * (size_t)v[1]],
                                     &c->s->xyz[3 * (size_t)v[2]]);
    if (d2 < c->dist2 || (d2 == c->dist2 && t < c->triangle)) {
        c->dist2 = d2;
        c->triangle = t;
        args->query->radius = std::sqrt(d2);
        return true;  // the query's radius shrank
    }
    return false;
}

}  // namespace

std::string embree_version() { return RTC_VERSION_STRING; }

EmbreeScene* embree_build(const double* xyz, uint32_t n_vertices, const uint32_t* triangles, uint32_t n_triangles,
                          std::string& err) {
    EmbreeScene* s = new EmbreeScene;
    s->device = rtcNewDevice("threads=1");
    if (!s->device) {
        err = "rtcNewDevice failed";
        delete s;
        return nullptr;
    }
    s->xyz.resize(3 * (size_t)n_vertices);
    for (size_t i = 0; i < s->xyz.size(); ++i) s->xyz[i] = (float)xyz[i];
    s->tri.assign(triangles, triangles + 3 * (size_t)n_triangles);
    s->scene = rtcNewScene(s->device);
    RTCGeometry g = rtcNewGeometry(s->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    float* vb = (float*)rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                n_vertices);
    unsigned* ib = (unsigned*)rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                      3 * sizeof(unsigned), n_triangles);
    for (size_t i = 0; i < s->xyz.size(); ++i) vb[i] = s->xyz[i];
    for (size_t i = 0; i < s->tri.size(); ++i) ib[i] = s->tri[i];
    rtcCommitGeometry(g);
    rtcAttachGeometry(s->scene, g);
    rtcReleaseGeometry(g);
    rtcCommitScene(s->scene);
    if (rtcGetDeviceError(s->device) != RTC_ERROR_NONE) {
        err = "Embree reported an error building the scene";
        embree_free(s);
        return nullptr;
    }
    return s;
}

void embree_free(EmbreeScene* s) {
    if (!s) return;
    if (s->scene) rtcReleaseScene(s->scene);
    if (s->device) rtcReleaseDevice(s->device);
    delete s;
}

void embree_closest(const EmbreeScene* s, const double* queries, uint32_t n, uint32_t* triangle, double* distance) {
    for (uint32_t i = 0; i < n; ++i) {
        RTCPointQuery q;
        q.x = (float)queries[3 * (size_t)i];
        q.y = (float)queries[3 * (size_t)i + 1];
        q.z = (float)queries[3 * (size_t)i + 2];
        q.time = 0.0f;
        q.radius = std::numeric_limits<float>::infinity();
        RTCPointQueryContext ctx;
        rtcInitPointQueryContext(&ctx);
        Closest c{s, 0xFFFFFFFFu, std::numeric_limits<float>::infinity()};
        rtcPointQuery(s->scene, &q, &ctx, on_triangle, &c);
        triangle[i] = c.triangle;
        distance[i] = std::sqrt((double)c.dist2);
    }
}

}  // namespace bench

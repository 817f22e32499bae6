// Control-mesh simplification: topology and geometry invariants checked by slow, independent
// references (std::map edge counts, link walks, brute-force point-triangle distances), quadric
// exactness on planes and a cube, memory sweeps, determinism, refused inputs.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "dffd/simplify.h"
#include "dffd/io/mesh.h"
#include "test_util.h"

namespace {

struct Mesh {
    std::vector<double> xyz;
    std::vector<uint32_t> tri;
    uint32_t nv() const { return (uint32_t)(xyz.size() / 3); }
    uint32_t nt() const { return (uint32_t)(tri.size() / 3); }
};

Mesh load(const std::string& path) {
    dffd_io::Mesh m;
    std::string err;
    const bool ok = dffd_io::read_mesh(path, m, err);
    INFO(err);
    REQUIRE(ok);
    Mesh out;
    out.xyz = m.xyz;
    out.tri = m.tri;
    return out;
}

// Runs the simplifier in an arena of exactly the queried size.
struct Run {
    std::vector<unsigned char> mem;
    dffd_simplify s;
    dffd_status status = DFFD_ERR_STATE;
    dffd_error err;
    Mesh out;
};

void run(Run& r, const Mesh& m, const dffd_simplify_options& opt) {
    dffd_simplify_limits l = {m.nv(), m.nt()};
    const size_t bytes = dffd_simplify_size(&l);
    REQUIRE(bytes > 0);
    r.mem.assign(bytes + 16, 0);
    dffd_arena arena;
    dffd_arena_init(&arena, r.mem.data(), r.mem.size());
    REQUIRE(dffd_simplify_init(&r.s, &arena, &l) == DFFD_OK);
    CHECK(arena.used == bytes);
    r.status = dffd_simplify_run(&r.s, m.xyz.data(), m.nv(), m.tri.data(), m.nt(), &opt, &r.err);
    CHECK(r.err.status == r.status);
    if (r.status != DFFD_OK) return;
    r.out.xyz.assign(r.s.out_xyz, r.s.out_xyz + 3 * (size_t)r.s.n_out_vertices);
    r.out.tri.assign(r.s.out_tri, r.s.out_tri + 3 * (size_t)r.s.n_out_triangles);
}

dffd_simplify_options options_for(uint32_t target) {
    dffd_simplify_options o;
    dffd_simplify_options_default(&o);
    o.target_vertices = target;
    return o;
}

void run(Run& r, const Mesh& m, uint32_t target) {
    run(r, m, options_for(target));
}

// ---------------------------------------------------------------------------------------------
// Reference topology: every edge in 1 or 2 triangles, no duplicate triangles, every vertex used,
// every vertex link one path (boundary) or one cycle (interior), consistent orientation.

struct Topology {
    std::string error;  // empty when valid
    long euler = 0;
    int boundary_loops = 0;
    size_t edges = 0;
};

Topology topology(const Mesh& m) {
    Topology t;
    std::map<std::pair<uint32_t, uint32_t>, int> edge_count;
    std::set<std::pair<uint32_t, uint32_t>> directed;
    std::set<std::array<uint32_t, 3>> faces;
    std::vector<std::vector<std::pair<uint32_t, uint32_t>>> link(m.nv());
    char buf[200];
    for (uint32_t f = 0; f < m.nt(); ++f) {
        const uint32_t* v = &m.tri[3 * (size_t)f];
        if (v[0] >= m.nv() || v[1] >= m.nv() || v[2] >= m.nv() || v[0] == v[1] || v[1] == v[2] ||
            v[0] == v[2]) {
            std::snprintf(buf, sizeof buf, "face %u is degenerate or out of range", f);
            t.error = buf;
            return t;
        }
        std::array<uint32_t, 3> key = {v[0], v[1], v[2]};
        std::sort(key.begin(), key.end());
        if (!faces.insert(key).second) {
            std::snprintf(buf, sizeof buf, "face %u duplicates another", f);
            t.error = buf;
            return t;
        }
        for (int k = 0; k < 3; ++k) {
            const uint32_t a = v[k], b = v[(k + 1) % 3], c = v[(k + 2) % 3];
            edge_count[{std::min(a, b), std::max(a, b)}]++;
            if (!directed.insert({a, b}).second && t.error.empty()) {
                std::snprintf(buf, sizeof buf, "directed edge %u->%u twice: orientation not consistent", a,
                              b);
                t.error = buf;
            }
            link[a].push_back({b, c});
        }
    }
    if (!t.error.empty()) return t;
    std::map<uint32_t, std::vector<uint32_t>> boundary_adj;
    for (const auto& e : edge_count) {
        if (e.second > 2) {
            std::snprintf(buf, sizeof buf, "edge %u-%u in %d faces", e.first.first, e.first.second, e.second);
            t.error = buf;
            return t;
        }
        if (e.second == 1) {
            boundary_adj[e.first.first].push_back(e.first.second);
            boundary_adj[e.first.second].push_back(e.first.first);
        }
    }
    for (uint32_t v = 0; v < m.nv(); ++v) {
        const auto& L = link[v];
        if (L.empty()) {
            std::snprintf(buf, sizeof buf, "vertex %u unused", v);
            t.error = buf;
            return t;
        }
        // The link edges must form one path or one cycle: walk from a degree-1 end if any.
        std::map<uint32_t, std::vector<size_t>> at;
        for (size_t i = 0; i < L.size(); ++i) {
            at[L[i].first].push_back(i);
            at[L[i].second].push_back(i);
        }
        uint32_t start = L[0].first;
        int ends = 0;
        for (const auto& p : at)
            if (p.second.size() == 1) {
                if (ends == 0) start = p.first;
                ++ends;
            }
        if (ends != 0 && ends != 2) {
            std::snprintf(buf, sizeof buf, "vertex %u: link has %d ends", v, ends);
            t.error = buf;
            return t;
        }
        std::vector<bool> used(L.size(), false);
        uint32_t cur = start;
        size_t walked = 0;
        for (;;) {
            size_t next = L.size();
            for (size_t i : at[cur])
                if (!used[i]) {
                    next = i;
                    break;
                }
            if (next == L.size()) break;
            used[next] = true;
            ++walked;
            cur = L[next].first == cur ? L[next].second : L[next].first;
        }
        if (walked != L.size()) {
            std::snprintf(buf, sizeof buf, "vertex %u: link is not one fan", v);
            t.error = buf;
            return t;
        }
    }
    // Boundary loops: components of the boundary graph (each boundary vertex has 2 boundary edges).
    std::set<uint32_t> seen;
    for (const auto& p : boundary_adj) {
        if (p.second.size() != 2) {
            t.error = "boundary vertex with " + std::to_string(p.second.size()) + " boundary edges";
            return t;
        }
        if (seen.count(p.first)) continue;
        ++t.boundary_loops;
        std::vector<uint32_t> stack = {p.first};
        while (!stack.empty()) {
            const uint32_t x = stack.back();
            stack.pop_back();
            if (!seen.insert(x).second) continue;
            for (uint32_t y : boundary_adj[x]) stack.push_back(y);
        }
    }
    t.edges = edge_count.size();
    t.euler = (long)m.nv() - (long)edge_count.size() + (long)m.nt();
    return t;
}

// ---------------------------------------------------------------------------------------------
// Reference geometry.

struct V3 {
    double x, y, z;
};
V3 at(const Mesh& m, uint32_t i) {
    return {m.xyz[3 * (size_t)i], m.xyz[3 * (size_t)i + 1], m.xyz[3 * (size_t)i + 2]};
}
V3 operator-(V3 a, V3 b) {
    return {a.x - b.x, a.y - b.y, a.z - b.z};
}
V3 operator+(V3 a, V3 b) {
    return {a.x + b.x, a.y + b.y, a.z + b.z};
}
V3 operator*(double s, V3 a) {
    return {s * a.x, s * a.y, s * a.z};
}
double dot(V3 a, V3 b) {
    return a.x * b.x + a.y * b.y + a.z * b.z;
}
V3 cross(V3 a, V3 b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
double norm(V3 a) {
    return std::sqrt(dot(a, a));
}

// Closest point of triangle abc to p, by its Voronoi regions (vertices, edges, face).
double point_triangle_distance(V3 p, V3 a, V3 b, V3 c) {
    const V3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = dot(ab, ap), d2 = dot(ac, ap);
    if (d1 <= 0 && d2 <= 0) return norm(p - a);
    const V3 bp = p - b;
    const double d3 = dot(ab, bp), d4 = dot(ac, bp);
    if (d3 >= 0 && d4 <= d3) return norm(p - b);
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return norm(p - (a + (d1 / (d1 - d3)) * ab));
    const V3 cp = p - c;
    const double d5 = dot(ab, cp), d6 = dot(ac, cp);
    if (d6 >= 0 && d5 <= d6) return norm(p - c);
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return norm(p - (a + (d2 / (d2 - d6)) * ac));
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
        return norm(p - (b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b)));
    const double den = 1.0 / (va + vb + vc);
    const double v = vb * den, w = vc * den;
    return norm(p - (a + v * ab + w * ac));
}

double distance_to_surface(V3 p, const Mesh& m) {
    double best = INFINITY;
    for (uint32_t f = 0; f < m.nt(); ++f) {
        const uint32_t* v = &m.tri[3 * (size_t)f];
        best = std::min(best, point_triangle_distance(p, at(m, v[0]), at(m, v[1]), at(m, v[2])));
    }
    return best;
}

// Largest distance from the vertices of `from` to the surface of `to` (one-sided Hausdorff on
// vertices).
double vertices_to_surface(const Mesh& from, const Mesh& to) {
    double worst = 0;
    for (uint32_t i = 0; i < from.nv(); ++i) worst = std::max(worst, distance_to_surface(at(from, i), to));
    return worst;
}

double diagonal(const Mesh& m) {
    V3 lo = at(m, 0), hi = lo;
    for (uint32_t i = 0; i < m.nv(); ++i) {
        const V3 p = at(m, i);
        lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
        hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
    }
    return norm(hi - lo);
}

double min_angle_deg(const Mesh& m) {
    double best = 180;
    for (uint32_t f = 0; f < m.nt(); ++f) {
        const uint32_t* v = &m.tri[3 * (size_t)f];
        for (int k = 0; k < 3; ++k) {
            const V3 a = at(m, v[k]), b = at(m, v[(k + 1) % 3]), c = at(m, v[(k + 2) % 3]);
            const double cs = dot(b - a, c - a) / (norm(b - a) * norm(c - a));
            best = std::min(best, std::acos(std::max(-1.0, std::min(1.0, cs))) * 180.0 / M_PI);
        }
    }
    return best;
}

double area(const Mesh& m, uint32_t f) {
    const uint32_t* v = &m.tri[3 * (size_t)f];
    return 0.5 * norm(cross(at(m, v[1]) - at(m, v[0]), at(m, v[2]) - at(m, v[0])));
}

// Smallest cosine between an output triangle's normal and that of the input triangle nearest
// to its centroid: negative for a fold (or a triangle spanning a concave pocket).
double worst_normal_cosine(const Mesh& out, const Mesh& in) {
    double worst = 1;
    for (uint32_t f = 0; f < out.nt(); ++f) {
        const uint32_t* v = &out.tri[3 * (size_t)f];
        const V3 a = at(out, v[0]), b = at(out, v[1]), c = at(out, v[2]);
        const V3 centroid = (1.0 / 3) * (a + b + c);
        const V3 n = cross(b - a, c - a);
        double best = INFINITY;
        V3 best_n = {0, 0, 0};
        for (uint32_t g = 0; g < in.nt(); ++g) {
            const uint32_t* w = &in.tri[3 * (size_t)g];
            const V3 p = at(in, w[0]), q = at(in, w[1]), r = at(in, w[2]);
            const double d = point_triangle_distance(centroid, p, q, r);
            if (d < best) {
                best = d;
                best_n = cross(q - p, r - p);
            }
        }
        worst = std::min(worst, dot(n, best_n) / (norm(n) * norm(best_n)));
    }
    return worst;
}

// Signed volume enclosed by a closed, consistently oriented mesh.
double volume(const Mesh& m) {
    double v = 0;
    for (uint32_t f = 0; f < m.nt(); ++f) {
        const uint32_t* t = &m.tri[3 * (size_t)f];
        v += dot(at(m, t[0]), cross(at(m, t[1]), at(m, t[2]))) / 6;
    }
    return v;
}

// Smallest triangle area over the mean triangle area.
double min_area_ratio(const Mesh& m) {
    double mn = INFINITY, sum = 0;
    for (uint32_t f = 0; f < m.nt(); ++f) {
        mn = std::min(mn, area(m, f));
        sum += area(m, f);
    }
    return mn / (sum / m.nt());
}

uint64_t hash_output(const dffd_simplify& s) {
    uint64_t h = test_util::fnv1a(s.out_xyz, sizeof(double) * 3 * s.n_out_vertices);
    h ^= test_util::fnv1a(s.out_tri, sizeof(uint32_t) * 3 * s.n_out_triangles) * 3;
    h ^= test_util::fnv1a(s.out_source, sizeof(uint32_t) * s.n_out_vertices) * 7;
    return h;
}

// ---------------------------------------------------------------------------------------------
// Synthetic meshes.

// n x n vertices on the plane z = cz + gx x + gy y, consistently oriented.
Mesh grid(int n, double cz, double gx, double gy) {
    Mesh m;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            m.xyz.push_back(i);
            m.xyz.push_back(j);
            m.xyz.push_back(cz + gx * i + gy * j);
        }
    for (int j = 0; j + 1 < n; ++j)
        for (int i = 0; i + 1 < n; ++i) {
            const uint32_t a = (uint32_t)(j * n + i), b = a + 1, c = a + (uint32_t)n, d = c + 1;
            m.tri.insert(m.tri.end(), {a, b, d, a, d, c});
        }
    return m;
}

// The surface of the cube [-1, 1]^3 with each face an n x n grid of quads (2 triangles each).
Mesh cube(int n) {
    Mesh m;
    std::map<std::array<long, 3>, uint32_t> index;
    auto vertex = [&](long x, long y, long z) {  // integer coordinates in [-n, n]
        const std::array<long, 3> key = {x, y, z};
        auto it = index.find(key);
        if (it != index.end()) return it->second;
        const uint32_t id = m.nv();
        index[key] = id;
        m.xyz.insert(m.xyz.end(), {(double)x / n, (double)y / n, (double)z / n});
        return id;
    };
    for (int axis = 0; axis < 3; ++axis)
        for (int side = -1; side <= 1; side += 2)
            for (int j = 0; j < n; ++j)
                for (int i = 0; i < n; ++i) {
                    uint32_t q[4];
                    const int us[4] = {i, i + 1, i + 1, i}, vs[4] = {j, j, j + 1, j + 1};
                    for (int k = 0; k < 4; ++k) {
                        long c[3];
                        c[axis] = side * n;
                        c[(axis + 1) % 3] = 2 * us[k] - n;
                        c[(axis + 2) % 3] = 2 * vs[k] - n;
                        q[k] = vertex(c[0], c[1], c[2]);
                    }
                    // (u, v, axis) is right-handed: counter-clockwise seen from +axis.
                    if (side > 0)
                        m.tri.insert(m.tri.end(), {q[0], q[1], q[2], q[0], q[2], q[3]});
                    else
                        m.tri.insert(m.tri.end(), {q[0], q[2], q[1], q[0], q[3], q[2]});
                }
    return m;
}

// Torus (genus 1) with nu x nv vertices.
Mesh torus(int nu, int nv) {
    Mesh m;
    for (int j = 0; j < nv; ++j)
        for (int i = 0; i < nu; ++i) {
            const double u = 2 * M_PI * i / nu, v = 2 * M_PI * j / nv;
            m.xyz.insert(m.xyz.end(),
                         {(3 + std::cos(v)) * std::cos(u), (3 + std::cos(v)) * std::sin(u), std::sin(v)});
        }
    for (int j = 0; j < nv; ++j)
        for (int i = 0; i < nu; ++i) {
            const uint32_t a = (uint32_t)(j * nu + i), b = (uint32_t)(j * nu + (i + 1) % nu);
            const uint32_t c = (uint32_t)(((j + 1) % nv) * nu + i),
                           d = (uint32_t)(((j + 1) % nv) * nu + (i + 1) % nu);
            m.tri.insert(m.tri.end(), {a, b, d, a, d, c});
        }
    return m;
}

// Icosahedron subdivided `levels` times, projected on the unit sphere.
Mesh icosphere(int levels) {
    const double t = (1 + std::sqrt(5.0)) / 2;
    Mesh m;
    m.xyz = {-1, t,  0,  1, t, 0,  -1, -t, 0,  1, -t, 0, 0,  -1, t,  0,  1, t,
             0,  -1, -t, 0, 1, -t, t,  0,  -1, t, 0,  1, -t, 0,  -1, -t, 0, 1};
    m.tri = {0, 11, 5,  0, 5,  1, 0, 1, 7, 0, 7,  10, 0, 10, 11, 1, 5, 9, 5, 11,
             4, 11, 10, 2, 10, 7, 6, 7, 1, 8, 3,  9,  4, 3,  4,  2, 3, 2, 6, 3,
             6, 8,  3,  8, 9,  4, 9, 5, 2, 4, 11, 6,  2, 10, 8,  6, 7, 9, 8, 1};
    for (int l = 0; l < levels; ++l) {
        std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
        auto midpoint = [&](uint32_t a, uint32_t b) {
            const auto key = std::make_pair(std::min(a, b), std::max(a, b));
            auto it = mid.find(key);
            if (it != mid.end()) return it->second;
            const uint32_t id = m.nv();
            for (int k = 0; k < 3; ++k) m.xyz.push_back(0.5 * (m.xyz[3 * a + k] + m.xyz[3 * b + k]));
            mid[key] = id;
            return id;
        };
        std::vector<uint32_t> out;
        for (uint32_t f = 0; f < m.nt(); ++f) {
            const uint32_t a = m.tri[3 * f], b = m.tri[3 * f + 1], c = m.tri[3 * f + 2];
            const uint32_t ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
            out.insert(out.end(), {a, ab, ca, b, bc, ab, c, ca, bc, ab, bc, ca});
        }
        m.tri = out;
    }
    for (uint32_t i = 0; i < m.nv(); ++i) {
        const double r = norm(at(m, i));
        for (int k = 0; k < 3; ++k) m.xyz[3 * i + k] /= r;
    }
    return m;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

TEST_CASE("head: control meshes of 30, 60, 120, 240 vertices are valid and close to the model") {
    const Mesh head = load(DFFD_DATA_DIR "/head_cgal.obj");
    REQUIRE(head.nv() == 1487);
    REQUIRE(head.nt() == 2918);
    const Topology in = topology(head);
    REQUIRE(in.error == "");
    CHECK(in.euler == -1);          // a sphere with three holes
    CHECK(in.boundary_loops == 3);  // neck and two eyes
    const double diag = diagonal(head);
    double previous_hausdorff = INFINITY;
    for (uint32_t n : {30u, 60u, 120u, 240u}) {
        CAPTURE(n);
        Run r;
        run(r, head, n);
        REQUIRE(r.status == DFFD_OK);
        const dffd_simplify_report& rep = r.s.report;
        CHECK(rep.outcome == DFFD_SIMPLIFY_REACHED_TARGET);
        CHECK(r.out.nv() == n);  // the target is reached exactly on the head
        CHECK(rep.vertices_out == r.out.nv());
        CHECK(rep.triangles_out == r.out.nt());
        CHECK(rep.vertices_in == 1487);
        CHECK(rep.collapses == 1487 - n);

        const Topology t = topology(r.out);
        CHECK_MESSAGE(t.error == "", t.error);
        CHECK(t.euler == in.euler);
        CHECK(t.boundary_loops == in.boundary_loops);

        // Shape: the guard refuses new triangles below 15 degrees; a few input triangles are
        // worse (1.97 degrees) and may survive improved, so the bound stated here is 10.
        const double angle = min_angle_deg(r.out);
        CAPTURE(angle);
        CHECK(angle > 10.0);
        CHECK(std::fabs(angle - rep.min_angle_out_deg) < 1e-6);
        const double area_ratio = min_area_ratio(r.out);
        CAPTURE(area_ratio);
        CHECK(area_ratio > 0.01);

        // Every control vertex near the model: within 5% of the box diagonal (the quadric
        // optimum of a convex patch lies outside it, the more so the coarser the mesh: 3% at
        // n = 30, 0.6% at n = 240).
        const double vertex_distance = vertices_to_surface(r.out, head);
        CAPTURE(vertex_distance / diag);
        CHECK(vertex_distance < 0.05 * diag);
        // The model's vertices near the control mesh, closer as it gets finer.
        const double hausdorff = vertices_to_surface(head, r.out);
        CAPTURE(hausdorff / diag);
        CHECK(hausdorff < 0.08 * diag);
        CHECK(hausdorff < previous_hausdorff);
        previous_hausdorff = hausdorff;
        // No fold: the eye sockets are pockets whose walls face sideways, so a control triangle
        // spanning one can be perpendicular to its nearest model triangle (cosine -0.25 at
        // n = 240), but none faces against the model.
        const double cosine = worst_normal_cosine(r.out, head);
        CAPTURE(cosine);
        CHECK(cosine > -0.5);
        MESSAGE("head n=" << n << ": faces " << r.out.nt() << ", min angle " << angle
                          << " deg, vertex distance " << vertex_distance / diag << " diag, hausdorff "
                          << hausdorff / diag << " diag, max error " << rep.max_error << ", min area/mean "
                          << area_ratio << ", worst normal cosine " << cosine);

        // The reported source is the nearest model vertex (brute force, ties to the lower index).
        for (uint32_t i = 0; i < r.out.nv(); ++i) {
            uint32_t best = 0;
            double bd = INFINITY;
            for (uint32_t k = 0; k < head.nv(); ++k) {
                const double d = dot(at(head, k) - at(r.out, i), at(head, k) - at(r.out, i));
                if (d < bd) {
                    bd = d;
                    best = k;
                }
            }
            CHECK(r.s.out_source[i] == best);
        }
        CHECK(rep.max_error >= rep.mean_error);
        CHECK(rep.max_error < 0.05 * diag);
    }
}

TEST_CASE("closed surfaces keep their genus: bunny (0), icosphere (0), torus (1)") {
    struct Case {
        std::string name;
        Mesh mesh;
        uint32_t target;
        long euler;
    };
    std::vector<Case> cases;
    cases.push_back({"bunny", load(DFFD_DATA_DIR "/bunny.obj"), 60, 2});
    cases.push_back({"icosphere", icosphere(3), 40, 2});
    cases.push_back({"torus", torus(32, 12), 40, 0});
    for (const Case& c : cases) {
        CAPTURE(c.name);
        const Topology in = topology(c.mesh);
        REQUIRE(in.error == "");
        REQUIRE(in.euler == c.euler);
        REQUIRE(in.boundary_loops == 0);
        Run r;
        run(r, c.mesh, c.target);
        REQUIRE(r.status == DFFD_OK);
        CHECK(r.s.report.outcome == DFFD_SIMPLIFY_REACHED_TARGET);
        CHECK(r.out.nv() == c.target);
        const Topology t = topology(r.out);
        CHECK_MESSAGE(t.error == "", t.error);
        CHECK(t.euler == c.euler);
        CHECK(t.boundary_loops == 0);
        CHECK(r.s.report.boundary_vertices_out == 0);
        const double diag = diagonal(c.mesh);
        CHECK(vertices_to_surface(r.out, c.mesh) < 0.05 * diag);
        CHECK(vertices_to_surface(c.mesh, r.out) < 0.08 * diag);
        const double cosine = worst_normal_cosine(r.out, c.mesh);
        CAPTURE(cosine);
        CHECK(cosine > 0.0);
        const double v_in = volume(c.mesh), v_out = volume(r.out);
        CAPTURE(v_out / v_in);
        CHECK(std::fabs(v_out / v_in - 1) < 0.15);  // 0.94, 0.94, 0.90
        MESSAGE(c.name << ": volume ratio " << v_out / v_in << ", worst normal cosine " << cosine);
    }
}

TEST_CASE("shape guard: from a good input no triangle below the bound is created") {
    const Mesh sphere = icosphere(3);  // min angle about 52 degrees
    for (double bound : {15.0, 30.0}) {
        CAPTURE(bound);
        dffd_simplify_options o;
        dffd_simplify_options_default(&o);
        o.target_vertices = 80;
        o.min_angle_deg = bound;
        Run r;
        run(r, sphere, o);
        REQUIRE(r.status == DFFD_OK);
        CHECK(r.out.nv() >= 80);
        CHECK(min_angle_deg(r.out) >= bound - 1e-9);
        CHECK(topology(r.out).error == "");
    }
}

TEST_CASE("quadrics: a plane collapses with zero error and stays flat") {
    for (int tilted = 0; tilted < 2; ++tilted) {
        CAPTURE(tilted);
        const Mesh g = tilted ? grid(12, 1.0, 0.25, -0.5) : grid(12, 0.0, 0.0, 0.0);
        Run r;
        run(r, g, 16);
        REQUIRE(r.status == DFFD_OK);
        CHECK(r.s.report.outcome == DFFD_SIMPLIFY_REACHED_TARGET);
        CHECK(r.out.nv() == 16);
        // Zero up to rounding: the error is the square root of a quadric value, so a rounding
        // residue of 1e-16 in the quadric shows as 1e-8 (exactly 0 on the axis-aligned plane).
        if (tilted)
            CHECK(r.s.report.max_error < 1e-6);
        else
            CHECK(r.s.report.max_error == 0.0);
        for (uint32_t i = 0; i < r.out.nv(); ++i) {
            const V3 p = at(r.out, i);
            if (tilted)
                CHECK(std::fabs(p.z - (1.0 + 0.25 * p.x - 0.5 * p.y)) < 1e-12);
            else
                CHECK(p.z == 0.0);
            CHECK(p.x >= -1e-12);  // inside the square: the boundary planes hold it
            CHECK(p.x <= 11 + 1e-12);
            CHECK(p.y >= -1e-12);
            CHECK(p.y <= 11 + 1e-12);
        }
        const Topology t = topology(r.out);
        CHECK_MESSAGE(t.error == "", t.error);
        CHECK(t.euler == 1);
        CHECK(t.boundary_loops == 1);
        // The four corners are kept: two boundary planes meet there.
        int corners = 0;
        for (uint32_t i = 0; i < r.out.nv(); ++i) {
            const V3 p = at(r.out, i);
            const bool x_end = std::fabs(p.x) < 1e-12 || std::fabs(p.x - 11) < 1e-12;
            const bool y_end = std::fabs(p.y) < 1e-12 || std::fabs(p.y - 11) < 1e-12;
            if (x_end && y_end) ++corners;
        }
        CHECK(corners == 4);
        // Summed area is that of the square (flat, no fold).
        double a = 0;
        for (uint32_t f = 0; f < r.out.nt(); ++f) a += area(r.out, f);
        const double expect = tilted ? 121.0 * std::sqrt(1 + 0.25 * 0.25 + 0.5 * 0.5) : 121.0;
        CHECK(std::fabs(a - expect) < 1e-9 * expect);
    }
}

TEST_CASE("quadrics: a cube asked for 8 vertices keeps its 8 corners") {
    const Mesh c = cube(4);
    Run r;
    run(r, c, 8);
    REQUIRE(r.status == DFFD_OK);
    CHECK(r.s.report.outcome == DFFD_SIMPLIFY_REACHED_TARGET);
    REQUIRE(r.out.nv() == 8);
    CHECK(r.out.nt() == 12);
    std::set<std::array<int, 3>> corners;
    for (uint32_t i = 0; i < 8; ++i) {
        const V3 p = at(r.out, i);
        CHECK(std::fabs(std::fabs(p.x) - 1) < 1e-12);
        CHECK(std::fabs(std::fabs(p.y) - 1) < 1e-12);
        CHECK(std::fabs(std::fabs(p.z) - 1) < 1e-12);
        corners.insert({p.x > 0, p.y > 0, p.z > 0});
    }
    CHECK(corners.size() == 8);
    CHECK(r.s.report.max_error < 1e-12);
    const Topology t = topology(r.out);
    CHECK_MESSAGE(t.error == "", t.error);
    CHECK(t.euler == 2);
}

TEST_CASE("no legal collapse left: a distinct outcome, not an error") {
    // An icosahedron whose every collapse would make an angle below 50 degrees.
    const Mesh ico = icosphere(0);
    dffd_simplify_options o;
    dffd_simplify_options_default(&o);
    o.target_vertices = 4;
    o.min_angle_deg = 50;
    Run r;
    run(r, ico, o);
    REQUIRE(r.status == DFFD_OK);
    CHECK(r.s.report.outcome == DFFD_SIMPLIFY_STUCK);
    CHECK(r.out.nv() == 12);
    CHECK(r.out.nt() == 20);
    CHECK(r.s.report.rejected_shape > 0);
    CHECK(r.s.report.collapses == 0);
    CHECK(r.s.report.heap_pushes == 30);  // every edge queued once
    CHECK(topology(r.out).error == "");
    // Without the shape bound the link condition alone stops it at a tetrahedron at best.
    o.min_angle_deg = 0;
    Run r2;
    run(r2, ico, o);
    REQUIRE(r2.status == DFFD_OK);
    CHECK(r2.out.nv() >= 4);
    CHECK(topology(r2.out).error == "");
    CHECK(topology(r2.out).euler == 2);
}

TEST_CASE("memory: the size query is exact, smaller arenas and failed carves give capacity errors") {
    const Mesh c = cube(2);
    dffd_simplify_limits l = {c.nv(), c.nt()};
    const size_t need = dffd_simplify_size(&l);
    REQUIRE(need > 0);
    alignas(16) static unsigned char mem[1 << 16];
    REQUIRE(need <= sizeof mem);
    for (size_t bytes = 0; bytes < need; ++bytes) {
        dffd_arena a;
        dffd_arena_init(&a, bytes ? mem : nullptr, bytes);
        dffd_simplify s;
        CAPTURE(bytes);
        CHECK(dffd_simplify_init(&s, &a, &l) == DFFD_ERR_CAPACITY);
        CHECK(a.used == 0);  // a failed init gives its memory back
    }
    dffd_arena a;
    dffd_arena_init(&a, mem, need);
    dffd_simplify s;
    REQUIRE(dffd_simplify_init(&s, &a, &l) == DFFD_OK);
    CHECK(a.used == need);
    const uint32_t carves = a.carves;
    CHECK(carves > 10);
    dffd_simplify_options o;
    dffd_simplify_options_default(&o);
    o.target_vertices = 8;
    for (uint32_t k = 1; k <= carves; ++k) {
        dffd_arena f;
        dffd_arena_init(&f, mem, sizeof mem);
        f.fail_at_carve = k;
        dffd_simplify t;
        CAPTURE(k);
        CHECK(dffd_simplify_init(&t, &f, &l) == DFFD_ERR_CAPACITY);
        CHECK(dffd_simplify_run(&t, c.xyz.data(), c.nv(), c.tri.data(), c.nt(), &o, nullptr) == DFFD_ERR_STATE);
        dffd_arena g;
        dffd_arena_init(&g, mem, need);
        REQUIRE(dffd_simplify_init(&t, &g, &l) == DFFD_OK);
        CHECK(dffd_simplify_run(&t, c.xyz.data(), c.nv(), c.tri.data(), c.nt(), &o, nullptr) == DFFD_OK);
        CHECK(t.n_out_vertices == 8);
    }
    // Limits out of range.
    dffd_simplify_limits bad = {0, 4};
    CHECK(dffd_simplify_size(&bad) == 0);
    bad = {4, 0};
    CHECK(dffd_simplify_size(&bad) == 0);
    bad = {4, 0x2aaaaaa1u};
    CHECK(dffd_simplify_size(&bad) == 0);
    CHECK(dffd_simplify_size(nullptr) == 0);
    CHECK(dffd_simplify_init(&s, &a, &bad) == DFFD_ERR_INVALID_ARGUMENT);
}

TEST_CASE("determinism: same input, same bytes; the object can be run again") {
    const Mesh head = load(DFFD_DATA_DIR "/head_cgal.obj");
    Run a, b;
    run(a, head, 60);
    run(b, head, 60);
    REQUIRE(a.status == DFFD_OK);
    REQUIRE(b.status == DFFD_OK);
    const uint64_t h = hash_output(a.s);
    CHECK(h == hash_output(b.s));
    CHECK(a.out.xyz == b.out.xyz);
    CHECK(a.out.tri == b.out.tri);
    // Rerun on the same object, after a different run.
    const dffd_simplify_options o30 = options_for(30), o60 = options_for(60);
    REQUIRE(dffd_simplify_run(&a.s, head.xyz.data(), head.nv(), head.tri.data(), head.nt(), &o30, nullptr) == DFFD_OK);
    CHECK(a.s.n_out_vertices == 30);
    REQUIRE(dffd_simplify_run(&a.s, head.xyz.data(), head.nv(), head.tri.data(), head.nt(), &o60, nullptr) == DFFD_OK);
    CHECK(hash_output(a.s) == h);
}

TEST_CASE("unused input vertices are ignored; the output maps back to used ones") {
    Mesh g = grid(8, 0, 0, 0);
    // Prepend an unused vertex far away: indices shift by one.
    g.xyz.insert(g.xyz.begin(), {100.0, 100.0, 100.0});
    for (uint32_t& i : g.tri) ++i;
    Run r;
    run(r, g, 10);
    REQUIRE(r.status == DFFD_OK);
    CHECK(r.s.report.vertices_in == 64);
    CHECK(r.out.nv() == 10);
    for (uint32_t i = 0; i < r.out.nv(); ++i) CHECK(r.s.out_source[i] != 0);
    CHECK(topology(r.out).error == "");
    // Target counts used vertices: 64 used, so 64 is out of range, 63 is fine.
    Run r2;
    run(r2, g, 64);
    CHECK(r2.status == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(std::string(r2.err.message) == "target vertex count out of range");
    CHECK(r2.err.item == DFFD_ITEM_VALUE);
    CHECK(r2.err.index == 64);
    CHECK(r2.err.item2 == DFFD_ITEM_COUNT);
    CHECK(r2.err.index2 == 64);
    Run r3;
    run(r3, g, 63);
    CHECK(r3.status == DFFD_OK);
    CHECK(r3.out.nv() == 63);
}

TEST_CASE("bad input: a status and an error record, never a crash") {
    const Mesh c = cube(2);
    // The record's message and what its items are; returns its first index.
    auto attempt = [](const Mesh& m, uint32_t target, dffd_status want, const char* message,
                      dffd_error_item item = DFFD_ITEM_NONE, dffd_error_item item2 = DFFD_ITEM_NONE) {
        Run r;
        dffd_simplify_limits l = {m.nv() ? m.nv() : 1, m.nt() ? m.nt() : 1};
        r.mem.assign(dffd_simplify_size(&l) + 16, 0);
        dffd_arena a;
        dffd_arena_init(&a, r.mem.data(), r.mem.size());
        REQUIRE(dffd_simplify_init(&r.s, &a, &l) == DFFD_OK);
        dffd_simplify_options o;
        dffd_simplify_options_default(&o);
        o.target_vertices = target;
        dffd_error e;
        const dffd_status st = dffd_simplify_run(&r.s, m.xyz.empty() ? nullptr : m.xyz.data(), m.nv(),
                                                 m.tri.empty() ? nullptr : m.tri.data(), m.nt(), &o, &e);
        CHECK(st == want);
        CHECK(e.status == want);
        CHECK(std::string(e.message) == message);
        CHECK(e.item == item);
        CHECK(e.item2 == item2);
        CHECK(r.s.n_out_vertices == 0);
        return e.index;
    };
    {
        Mesh m = c;
        m.xyz[3 * 5 + 1] = NAN;
        CHECK(attempt(m, 8, DFFD_ERR_INVALID_ARGUMENT, "non-finite vertex coordinate", DFFD_ITEM_VERTEX) == 5);
        m.xyz[3 * 5 + 1] = -INFINITY;
        CHECK(attempt(m, 8, DFFD_ERR_INVALID_ARGUMENT, "non-finite vertex coordinate", DFFD_ITEM_VERTEX) == 5);
    }
    {
        Mesh m = c;
        m.tri[3 * 7 + 2] = m.nv();
        CHECK(attempt(m, 8, DFFD_ERR_INVALID_ARGUMENT, "vertex index out of range", DFFD_ITEM_TRIANGLE,
                      DFFD_ITEM_VALUE) == 7);
    }
    attempt(c, 3, DFFD_ERR_INVALID_ARGUMENT, "target vertex count out of range", DFFD_ITEM_VALUE,
            DFFD_ITEM_COUNT);
    attempt(c, c.nv(), DFFD_ERR_INVALID_ARGUMENT, "target vertex count out of range", DFFD_ITEM_VALUE,
            DFFD_ITEM_COUNT);
    attempt(c, 0xffffffffu, DFFD_ERR_INVALID_ARGUMENT, "target vertex count out of range", DFFD_ITEM_VALUE,
            DFFD_ITEM_COUNT);
    attempt(Mesh{}, 8, DFFD_ERR_INVALID_ARGUMENT, "null pointer");
    {
        Mesh m = c;
        m.tri.clear();
        Run r;
        dffd_simplify_limits l = {m.nv(), 4};
        r.mem.assign(dffd_simplify_size(&l) + 16, 0);
        dffd_arena a;
        dffd_arena_init(&a, r.mem.data(), r.mem.size());
        REQUIRE(dffd_simplify_init(&r.s, &a, &l) == DFFD_OK);
        dffd_simplify_options o;
        dffd_simplify_options_default(&o);
        o.target_vertices = 8;
        const uint32_t dummy = 0;
        dffd_error e;
        CHECK(dffd_simplify_run(&r.s, m.xyz.data(), m.nv(), &dummy, 0, &o, &e) == DFFD_ERR_INVALID_ARGUMENT);
        CHECK(std::string(e.message) == "empty mesh");
        CHECK(dffd_simplify_run(&r.s, m.xyz.data(), 0, &dummy, 0, &o, &e) == DFFD_ERR_INVALID_ARGUMENT);
        CHECK(std::string(e.message) == "empty mesh");
        // More than the limits: capacity.
        const Mesh big = cube(3);
        CHECK(dffd_simplify_run(&r.s, big.xyz.data(), big.nv(), big.tri.data(), big.nt(), &o, &e) ==
              DFFD_ERR_CAPACITY);
        CHECK(std::string(e.message) == "mesh larger than the limits");
        CHECK(dffd_simplify_run(&r.s, m.xyz.data(), m.nv(), &dummy, 1, nullptr, &e) == DFFD_ERR_INVALID_ARGUMENT);
        CHECK(std::string(e.message) == "null pointer");
        CHECK(dffd_simplify_run(nullptr, m.xyz.data(), m.nv(), &dummy, 1, &o, &e) == DFFD_ERR_INVALID_ARGUMENT);
        dffd_simplify fresh;
        std::memset(&fresh, 0, sizeof fresh);
        CHECK(dffd_simplify_run(&fresh, m.xyz.data(), m.nv(), &dummy, 1, &o, &e) == DFFD_ERR_STATE);
        CHECK(e.status == DFFD_ERR_STATE);
        CHECK(std::string(e.message) == dffd_status_str(DFFD_ERR_STATE));
        CHECK(e.item == DFFD_ITEM_NONE);
        // A success clears the record.
        const Mesh g = grid(4, 0, 0, 0);
        Run ok;
        run(ok, g, 8);
        REQUIRE(ok.status == DFFD_OK);
        CHECK(std::string(ok.err.message) == "ok");
        CHECK(ok.err.item == DFFD_ITEM_NONE);
    }
    {
        Mesh m = c;
        m.tri[3 * 4 + 1] = m.tri[3 * 4];
        CHECK(attempt(m, 8, DFFD_ERR_DEGENERATE, "triangle with a repeated vertex", DFFD_ITEM_TRIANGLE) == 4);
    }
    {  // a third triangle on an edge of the cube
        Mesh m = c;
        const uint32_t a = m.tri[0], b = m.tri[1];
        m.xyz.insert(m.xyz.end(), {5.0, 5.0, 5.0});
        m.tri.insert(m.tri.end(), {a, b, m.nv() - 1});
        attempt(m, 8, DFFD_ERR_DEGENERATE, "non-manifold edge", DFFD_ITEM_VERTEX, DFFD_ITEM_VERTEX);
    }
    {  // two grids touching at one vertex (a bowtie)
        Mesh m = grid(3, 0, 0, 0);
        const uint32_t off = m.nv();
        const Mesh g2 = grid(3, 1, 0, 0);
        for (size_t i = 0; i < g2.xyz.size(); ++i)
            m.xyz.push_back(g2.xyz[i] + (i % 3 == 0 ? 2.0 : i % 3 == 1 ? 2.0 : 0.0));
        for (uint32_t i : g2.tri)
            m.tri.push_back(i == 0 ? 8 : i + off);  // its corner 0 is the first grid's 8
        CHECK(attempt(m, 8, DFFD_ERR_DEGENERATE, "non-manifold vertex", DFFD_ITEM_VERTEX) == 8);
    }
    {  // two tetrahedra sharing a vertex: its link is two closed fans
        Mesh m;
        m.xyz = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, -1, 0, 0, 0, -1, 0, 0, 0, -1};
        m.tri = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3, 0, 5, 4, 0, 4, 6, 0, 6, 5, 4, 5, 6};
        CHECK(attempt(m, 5, DFFD_ERR_DEGENERATE, "non-manifold vertex", DFFD_ITEM_VERTEX) == 0);
    }
    {  // the same triangle twice, in either orientation (a pillow of two triangles, and on a cube)
        Mesh m;
        m.xyz = {0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 5, 5, 6, 5, 5};
        m.tri = {0, 1, 2, 0, 2, 1, 2, 3, 4};
        attempt(m, 4, DFFD_ERR_DEGENERATE, "duplicate triangle", DFFD_ITEM_TRIANGLE, DFFD_ITEM_TRIANGLE);
    }
    {  // options out of range
        dffd_simplify_options good;
        dffd_simplify_options_default(&good);
        good.target_vertices = 8;
        const char* named[7] = {"min_angle_deg not in [0, 50]", "min_angle_deg not in [0, 50]",
                                "max_normal_turn_deg not in (0, 180]", "max_normal_turn_deg not in (0, 180]",
                                "boundary_weight not in [0, 1e12]", "boundary_weight not in [0, 1e12]",
                                "endpoints_only not 0 or 1"};
        for (int k = 0; k < 7; ++k) {
            CAPTURE(k);
            dffd_simplify_options o = good;
            if (k == 0) o.min_angle_deg = 55;
            if (k == 1) o.min_angle_deg = NAN;
            if (k == 2) o.max_normal_turn_deg = 0;
            if (k == 3) o.max_normal_turn_deg = 181;
            if (k == 4) o.boundary_weight = -1;
            if (k == 5) o.boundary_weight = INFINITY;
            if (k == 6) o.endpoints_only = 2;
            Run r;
            run(r, c, o);
            CHECK(r.status == DFFD_ERR_INVALID_ARGUMENT);
            CHECK(std::string(r.err.message) == named[k]);
        }
    }
}

TEST_CASE("scale invariance: the head scaled by 1e-6 and 1e6 and moved gives the same mesh") {
    const Mesh head = load(DFFD_DATA_DIR "/head_cgal.obj");
    Run ref;
    run(ref, head, 60);
    REQUIRE(ref.status == DFFD_OK);
    for (double s : {0x1p-20, 0x1p20}) {
        CAPTURE(s);
        Mesh m = head;
        for (double& x : m.xyz) x *= s;  // powers of two: exact
        Run r;
        run(r, m, 60);
        REQUIRE(r.status == DFFD_OK);
        CHECK(r.out.tri == ref.out.tri);
        REQUIRE(r.out.xyz.size() == ref.out.xyz.size());
        for (size_t i = 0; i < r.out.xyz.size(); ++i) CHECK(r.out.xyz[i] == ref.out.xyz[i] * s);
    }
    Mesh moved = head;
    for (size_t i = 0; i < moved.xyz.size(); ++i) moved.xyz[i] += (i % 3 == 0 ? 1000.0 : -250.0);
    Run r;
    run(r, moved, 60);
    REQUIRE(r.status == DFFD_OK);
    CHECK(r.out.nv() == 60);
    CHECK(topology(r.out).error == "");
    CHECK(vertices_to_surface(r.out, moved) < 0.05 * diagonal(moved));
}

TEST_CASE("endpoints only: every control vertex is a model vertex; the optimum lowers the error") {
    const Mesh head = load(DFFD_DATA_DIR "/head_cgal.obj");
    dffd_simplify_options o;
    dffd_simplify_options_default(&o);
    o.target_vertices = 60;
    o.endpoints_only = 1;
    Run snap, opt;
    run(snap, head, o);
    run(opt, head, 60);
    REQUIRE(snap.status == DFFD_OK);
    REQUIRE(opt.status == DFFD_OK);
    CHECK(snap.out.nv() == 60);
    CHECK(topology(snap.out).error == "");
    for (uint32_t i = 0; i < snap.out.nv(); ++i) {
        const uint32_t k = snap.s.out_source[i];
        CHECK(snap.out.xyz[3 * i] == head.xyz[3 * k]);
        CHECK(snap.out.xyz[3 * i + 1] == head.xyz[3 * k + 1]);
        CHECK(snap.out.xyz[3 * i + 2] == head.xyz[3 * k + 2]);
    }
    CAPTURE(snap.s.report.mean_error);
    CAPTURE(opt.s.report.mean_error);
    CHECK(opt.s.report.mean_error < 0.9 * snap.s.report.mean_error);
    CHECK(vertices_to_surface(head, opt.out) < vertices_to_surface(head, snap.out));
}

TEST_CASE("several components: a tetrahedron and a lone triangle survive whole beside a sphere") {
    Mesh m = icosphere(1);  // 42 vertices, Euler 2
    const uint32_t tet0 = m.nv();
    m.xyz.insert(m.xyz.end(), {3, 0, 0, 4, 0, 0, 3, 1, 0, 3, 0, 1});
    m.tri.insert(m.tri.end(), {tet0, tet0 + 2, tet0 + 1, tet0, tet0 + 1, tet0 + 3, tet0, tet0 + 3, tet0 + 2,
                               tet0 + 1, tet0 + 2, tet0 + 3});
    const uint32_t tri0 = m.nv();
    m.xyz.insert(m.xyz.end(), {-3, 0, 0, -4, 0, 0, -3, 1, 0});
    m.tri.insert(m.tri.end(), {tri0, tri0 + 1, tri0 + 2});
    const Topology in = topology(m);
    REQUIRE(in.error == "");
    REQUIRE(in.euler == 5);
    dffd_simplify_options o;
    dffd_simplify_options_default(&o);
    o.target_vertices = 4;
    o.min_angle_deg = 0;  // let the sphere go as far as topology allows
    Run r;
    run(r, m, o);
    REQUIRE(r.status == DFFD_OK);
    CHECK(r.s.report.outcome == DFFD_SIMPLIFY_STUCK);  // every edge was tried
    const Topology t = topology(r.out);
    CHECK_MESSAGE(t.error == "", t.error);
    CHECK(t.euler == 5);
    CHECK(t.boundary_loops == 1);
    int tet = 0, lone = 0;
    for (uint32_t i = 0; i < r.out.nv(); ++i) {
        tet += r.s.out_source[i] >= tet0 && r.s.out_source[i] < tri0;
        lone += r.s.out_source[i] >= tri0;
    }
    CHECK(tet == 4);
    CHECK(lone == 3);
    CHECK(r.out.nv() >= 11);  // the sphere cannot go below a tetrahedron
}

TEST_CASE("quadric optimum: a cube with its corners pushed in gets them back") {
    // Each corner vertex moved inwards along the diagonal by 0.05 (0.087 away; the face spacing
    // is 0.25): the face planes still meet at the true corner, which no input vertex holds, and
    // no endpoint or midpoint of an input edge lies within 0.08 of it.
    Mesh c = cube(8);
    for (uint32_t i = 0; i < c.nv(); ++i) {
        double* p = &c.xyz[3 * i];
        if (std::fabs(std::fabs(p[0]) - 1) < 1e-12 && std::fabs(std::fabs(p[1]) - 1) < 1e-12 &&
            std::fabs(std::fabs(p[2]) - 1) < 1e-12)
            for (int k = 0; k < 3; ++k) p[k] *= 0.95;
    }
    Run r;
    run(r, c, 8);
    REQUIRE(r.status == DFFD_OK);
    REQUIRE(r.out.nv() == 8);
    for (uint32_t i = 0; i < 8; ++i) {
        const V3 p = at(r.out, i);
        CAPTURE(p.x);
        CAPTURE(p.y);
        CAPTURE(p.z);
        const V3 corner = {p.x > 0 ? 1.0 : -1.0, p.y > 0 ? 1.0 : -1.0, p.z > 0 ? 1.0 : -1.0};
        CHECK(norm(p - corner) < 0.03);
    }
    CHECK(topology(r.out).error == "");
}

TEST_CASE("near-singular quadrics fall back to endpoints and midpoints on a plane with 1e-9 noise") {
    Mesh g = grid(10, 0, 0, 0);
    test_util::Rng rng(5);
    for (uint32_t i = 0; i < g.nv(); ++i) g.xyz[3 * i + 2] = 1e-9 * (rng.uniform() - 0.5);
    Run r;
    run(r, g, 12);
    REQUIRE(r.status == DFFD_OK);
    CHECK(r.out.nv() == 12);
    // x and y are then repeated midpoints of grid coordinates: multiples of 2^-10 (the
    // internal scaling by 2^-4 about 4.5 is exact); a minimiser of the noise would not be.
    for (uint32_t i = 0; i < r.out.nv(); ++i) {
        const V3 p = at(r.out, i);
        CAPTURE(p.x);
        CAPTURE(p.y);
        CHECK(std::floor(p.x * 1024) == p.x * 1024);
        CHECK(std::floor(p.y * 1024) == p.y * 1024);
        CHECK(std::fabs(p.z) < 1e-9);
    }
    CHECK(topology(r.out).error == "");
}

TEST_CASE("orientation guard alone (shape guard off) keeps the bunny unfolded") {
    const Mesh bunny = load(DFFD_DATA_DIR "/bunny.obj");
    dffd_simplify_options o;
    dffd_simplify_options_default(&o);
    o.target_vertices = 100;
    o.min_angle_deg = 0;
    Run r;
    run(r, bunny, o);
    REQUIRE(r.status == DFFD_OK);
    CHECK(r.out.nv() == 100);
    CHECK(topology(r.out).error == "");
    const double cosine = worst_normal_cosine(r.out, bunny);
    CAPTURE(cosine);
    CHECK(cosine > 0.0);
    CHECK(std::fabs(volume(r.out) / volume(bunny) - 1) < 0.15);
    CHECK(r.s.report.rejected_flip > 0);
}

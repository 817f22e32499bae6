// Shared pieces of the benchmarks (see bench_common.h).
#include "bench_common.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <thread>
#include <unordered_map>

#include "dffd/platform.h"
#include "dffd/simplify.h"
#include "dffd/synth/rng.h"

#ifndef DFFD_BENCH_FLAGS
#define DFFD_BENCH_FLAGS "?"
#endif

namespace bench {

using dffd_synth::Rng;

std::vector<double> uniform_points(uint32_t n, uint64_t seed) {
    Rng r{seed};
    std::vector<double> p(3 * (size_t)n);
    for (double& v : p) v = r.uniform();
    return p;
}

std::vector<double> clustered_points(uint32_t n, uint64_t seed) {
    Rng r{seed};
    const int k = 20;
    std::vector<double> centres(3 * k), sigma(k);
    for (int c = 0; c < k; ++c) {
        for (int d = 0; d < 3; ++d) centres[3 * c + d] = r.uniform();
        sigma[c] = 0.002 + 0.05 * r.uniform();
    }
    std::vector<double> p(3 * (size_t)n);
    for (uint32_t i = 0; i < n; ++i) {
        const int c = (int)(r.next() % k);
        for (int d = 0; d < 3; ++d) p[3 * (size_t)i + d] = centres[3 * c + d] + sigma[c] * r.normal();
    }
    return p;
}

std::vector<double> sphere_points(uint32_t n, uint64_t seed) {
    Rng r{seed};
    std::vector<double> p(3 * (size_t)n);
    for (uint32_t i = 0; i < n; ++i) {
        double x = r.normal(), y = r.normal(), z = r.normal();
        const double s = (1.0 + 0.01 * r.uniform()) / std::sqrt(x * x + y * y + z * z);
        p[3 * (size_t)i] = x * s;
        p[3 * (size_t)i + 1] = y * s;
        p[3 * (size_t)i + 2] = z * s;
    }
    return p;
}

std::vector<double> make_points(const std::string& d, uint32_t n, uint64_t seed) {
    if (d == "clustered") return clustered_points(n, seed);
    if (d == "sphere") return sphere_points(n, seed);
    return uniform_points(n, seed);
}

Stats summarize(std::vector<double> s) {
    Stats st;
    if (s.empty()) return st;
    std::sort(s.begin(), s.end());
    st.min = s.front();
    st.max = s.back();
    st.median = s.size() % 2 ? s[s.size() / 2] : 0.5 * (s[s.size() / 2 - 1] + s[s.size() / 2]);
    return st;
}

std::string header_line() {
    std::string cpu = "unknown";
    if (FILE* f = std::fopen("/proc/cpuinfo", "r")) {
        char line[512];
        while (std::fgets(line, sizeof line, f)) {
            if (!std::strncmp(line, "model name", 10)) {
                const char* c = std::strchr(line, ':');
                if (c) {
                    cpu = c + 2;
                    while (!cpu.empty() && (cpu.back() == '\n' || cpu.back() == '\r')) cpu.pop_back();
                }
                break;
            }
        }
        std::fclose(f);
    }
    const char* commit = std::getenv("DFFD_COMMIT");
    char date[64];
    const std::time_t t = std::time(nullptr);
    std::strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
    std::string h = "# machine=" + cpu + "; cpus=" + std::to_string(std::thread::hardware_concurrency()) +
                    "; compiler=g++ " + __VERSION__ + "; flags=" + DFFD_BENCH_FLAGS +
                    "; commit=" + (commit ? commit : "unknown") + "; date=" + date;
    return h;
}

double now() { return dffd_platform_seconds(); }

std::vector<uint32_t> parse_list(const char* s) {
    std::vector<uint32_t> v;
    while (*s) {
        char* end = nullptr;
        const unsigned long x = std::strtoul(s, &end, 10);
        if (end == s) break;
        v.push_back((uint32_t)x);
        s = *end == ',' ? end + 1 : end;
    }
    return v;
}

std::vector<double> parse_doubles(const char* s) {
    std::vector<double> v;
    while (*s) {
        char* end = nullptr;
        const double x = std::strtod(s, &end);
        if (end == s) break;
        v.push_back(x);
        s = *end == ',' ? end + 1 : end;
    }
    return v;
}

int repeats_for(double first, double budget, int lo, int hi) {
    const double r = first > 0.0 ? budget / first : (double)hi;
    return r >= hi ? hi : r <= lo ? lo : (int)r;
}

dffd_io::Mesh subdivide(const dffd_io::Mesh& m) {
    dffd_io::Mesh out;
    out.xyz = m.xyz;
    out.tri.reserve(4 * m.tri.size());
    std::unordered_map<uint64_t, uint32_t> mid;
    mid.reserve(2 * m.tri.size());
    auto midpoint = [&](uint32_t a, uint32_t b) {
        const uint64_t key = a < b ? ((uint64_t)a << 32 | b) : ((uint64_t)b << 32 | a);
        auto it = mid.find(key);
        if (it != mid.end()) return it->second;
        const uint32_t v = (uint32_t)(out.xyz.size() / 3);
        for (int k = 0; k < 3; ++k) out.xyz.push_back(0.5 * (m.xyz[3 * (size_t)a + k] + m.xyz[3 * (size_t)b + k]));
        mid.emplace(key, v);
        return v;
    };
    for (size_t t = 0; t < m.tri.size(); t += 3) {
        const uint32_t a = m.tri[t], b = m.tri[t + 1], c = m.tri[t + 2];
        const uint32_t ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
        const uint32_t quad[12] = {a, ab, ca, ab, b, bc, ca, bc, c, ab, bc, ca};
        out.tri.insert(out.tri.end(), quad, quad + 12);
    }
    return out;
}

dffd_io::Mesh smooth(const dffd_io::Mesh& m) {
    const size_t n = m.vertex_count();
    std::vector<double> sum(3 * n, 0.0);
    std::vector<uint32_t> count(n, 0);
    for (size_t t = 0; t < m.tri.size(); t += 3)
        for (int e = 0; e < 3; ++e) {  // each directed edge of each triangle: interior edges count twice
            const uint32_t a = m.tri[t + e], b = m.tri[t + (e + 1) % 3];
            for (int k = 0; k < 3; ++k) {
                sum[3 * (size_t)a + k] += m.xyz[3 * (size_t)b + k];
                sum[3 * (size_t)b + k] += m.xyz[3 * (size_t)a + k];
            }
            ++count[a];
            ++count[b];
        }
    dffd_io::Mesh out = m;
    for (size_t v = 0; v < n; ++v)
        if (count[v])
            for (int k = 0; k < 3; ++k)
                out.xyz[3 * v + k] = 0.5 * (m.xyz[3 * v + k] + sum[3 * v + k] / count[v]);
    return out;
}

bool control_mesh(const dffd_io::Mesh& model, uint32_t target, std::vector<double>& xyz, std::vector<uint32_t>& tri,
                  std::string& err) {
    const uint32_t n = (uint32_t)model.vertex_count(), nt = (uint32_t)model.triangle_count();
    dffd_simplify_limits sl{n, nt};
    std::vector<unsigned char> mem(dffd_simplify_size(&sl) + DFFD_ARENA_ALIGN);
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), mem.size());
    dffd_simplify simp;
    dffd_simplify_options so;
    dffd_simplify_options_default(&so);
    so.target_vertices = target;
    dffd_status st = dffd_simplify_init(&simp, &a, &sl);
    if (st == DFFD_OK) st = dffd_simplify_run(&simp, model.xyz.data(), n, model.tri.data(), nt, &so, nullptr);
    if (st != DFFD_OK) {
        err = std::string("control mesh of ") + std::to_string(target) + " vertices: " + dffd_status_str(st);
        return false;
    }
    xyz.assign(simp.out_xyz, simp.out_xyz + 3 * (size_t)simp.n_out_vertices);
    tri.assign(simp.out_tri, simp.out_tri + 3 * (size_t)simp.n_out_triangles);
    return true;
}

double loglog_slope(const std::vector<double>& x, const std::vector<double>& y) {
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    int k = 0;
    for (size_t i = 0; i < x.size() && i < y.size(); ++i) {
        if (!(x[i] > 0.0) || !(y[i] > 0.0)) continue;
        const double lx = std::log(x[i]), ly = std::log(y[i]);
        sx += lx;
        sy += ly;
        sxx += lx * lx;
        sxy += lx * ly;
        ++k;
    }
    const double den = k * sxx - sx * sx;
    if (k < 2 || !(den > 0.0)) return std::nan("");
    return (k * sxy - sx * sy) / den;
}

}  // namespace bench

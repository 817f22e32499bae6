// Rendering and texturing (dffd/render/render.h, texture.h) and the image and colour formats
// (dffd/io/png.h, pnm.h, the PLY colours of mesh.h):
//   - coverage: single triangles cover exactly the pixel centres that an independent
//     point-in-triangle test accepts under the documented fill convention (c + (e, e^2) inside),
//     a jittered grid of triangles covers its rectangle's pixels exactly once, a triangle
//     crossing the camera plane covers what ray casting hits;
//   - depth: a near triangle hides a far one in either drawing order; dots are depth-tested;
//   - colours interpolate (perspective-correctly) to within one level of the exact value;
//   - PNG: CRC-32 and Adler-32 against known values, and files that a decoder written here
//     (chunks, CRCs, an inflater for stored and fixed-code blocks, the five filters) reads back
//     to the same pixels;
//   - PGM/PPM and PLY colours read back; bad files are refused with the file in the message;
//   - texture: two parallel squares, one in front of the other, seen by two cameras whose images
//     are computed by ray casting a known texture: the recovered colours match it and no vertex
//     of the back square takes the front square's colour.
#include <doctest/doctest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "dffd/io/mesh.h"
#include "dffd/io/png.h"
#include "dffd/io/pnm.h"
#include "dffd/render/render.h"
#include "test_util.h"
#include "dffd/render/texture.h"

namespace {

using dffd_render::Camera;
using dffd_render::Framebuffer;
using test_util::Rng;

// A directory of its own, removed with what it holds.
struct TempDir {
    std::filesystem::path dir;
    TempDir() {
        dir = std::filesystem::temp_directory_path() / ("dffd_test_render_" + std::to_string(getpid()));
        std::filesystem::create_directories(dir);
    }
    ~TempDir() {
        std::error_code ec;
        std::filesystem::remove_all(dir, ec);
    }
};

// ---------------------------------------------------------------------------------------------
// An independent PNG reader: chunks with a bitwise CRC, a zlib/DEFLATE inflater for stored and
// fixed-code blocks (RFC 1951's decoding procedure, canonical codes decoded bit by bit), Adler-32,
// and the five reconstruction filters.

uint32_t crc_bitwise(const uint8_t* d, size_t n) {
    uint32_t c = 0xffffffffu;
    for (size_t i = 0; i < n; ++i) {
        c ^= d[i];
        for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    }
    return ~c;
}

uint32_t adler_plain(const uint8_t* d, size_t n) {
    uint64_t a = 1, b = 0;
    for (size_t i = 0; i < n; ++i) {
        a = (a + d[i]) % 65521;
        b = (b + a) % 65521;
    }
    return (uint32_t)((b << 16) | a);
}

struct Bits {
    const uint8_t* d;
    size_t n, pos = 0;
    uint32_t buf = 0;
    int cnt = 0;
    bool bad = false;
    uint32_t get(int need) {
        uint64_t v = buf;
        while (cnt < need) {
            if (pos >= n) {
                bad = true;
                return 0;
            }
            v |= (uint64_t)d[pos++] << cnt;
            cnt += 8;
        }
        buf = (uint32_t)(v >> need);
        cnt -= need;
        return (uint32_t)(v & ((1ull << need) - 1));
    }
};

struct Huffman {
    uint16_t count[16] = {};
    uint16_t symbol[288] = {};
    explicit Huffman(const uint8_t* lengths, int n) {
        for (int s = 0; s < n; ++s) count[lengths[s]]++;
        count[0] = 0;
        uint16_t offs[16] = {};
        for (int l = 1; l < 16; ++l) offs[l] = (uint16_t)(offs[l - 1] + count[l - 1]);
        for (int s = 0; s < n; ++s)
            if (lengths[s]) symbol[offs[lengths[s]]++] = (uint16_t)s;
    }
    // Canonical codes: the codes of one length are consecutive, and longer codes follow the
    // shorter ones' range shifted left (RFC 1951 3.2.2).
    int decode(Bits& b) const {
        int code = 0, first = 0, index = 0;
        for (int len = 1; len < 16; ++len) {
            code |= (int)b.get(1);
            const int c = count[len];
            if (code - first < c) return symbol[index + code - first];
            index += c;
            first = (first + c) << 1;
            code <<= 1;
        }
        return -1;
    }
};

bool inflate_test(const uint8_t* d, size_t n, std::vector<uint8_t>& out) {
    static const int lbase[29] = {3,  4,  5,  6,  7,  8,  9,  10, 11,  13,  15,  17,  19,  23, 27,
                                  31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195, 227, 258};
    static const int lext[29] = {0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0};
    static const int dbase[30] = {1,    2,    3,    4,    5,    7,    9,    13,    17,    25,
                                  33,   49,   65,   97,   129,  193,  257,  385,   513,   769,
                                  1025, 1537, 2049, 3073, 4097, 6145, 8193, 12289, 16385, 24577};
    static const int dext[30] = {0, 0, 0, 0, 1, 1, 2, 2,  3,  3,  4,  4,  5,  5,  6,
                                 6, 7, 7, 8, 8, 9, 9, 10, 10, 11, 11, 12, 12, 13, 13};
    uint8_t fl[288], fd[30];
    for (int s = 0; s < 288; ++s) fl[s] = s < 144 ? 8 : s < 256 ? 9 : s < 280 ? 7 : 8;
    for (uint8_t& x : fd) x = 5;
    const Huffman lit(fl, 288), dist(fd, 30);
    Bits b{d, n};
    for (bool last = false; !last;) {
        last = b.get(1) != 0;
        const uint32_t type = b.get(2);
        if (type == 0) {
            b.buf = 0;
            b.cnt = 0;
            if (b.pos + 4 > n) return false;
            const uint32_t len = d[b.pos] | (uint32_t)d[b.pos + 1] << 8,
                           nlen = d[b.pos + 2] | (uint32_t)d[b.pos + 3] << 8;
            b.pos += 4;
            if ((len ^ 0xffffu) != nlen || b.pos + len > n) return false;
            out.insert(out.end(), d + b.pos, d + b.pos + len);
            b.pos += len;
        } else if (type == 1) {
            for (;;) {
                const int s = lit.decode(b);
                if (s < 0 || b.bad) return false;
                if (s < 256) {
                    out.push_back((uint8_t)s);
                    continue;
                }
                if (s == 256) break;
                if (s > 285) return false;
                const int len = lbase[s - 257] + (int)b.get(lext[s - 257]);
                const int ds = dist.decode(b);
                if (ds < 0 || ds >= 30) return false;
                const size_t back = (size_t)dbase[ds] + b.get(dext[ds]);
                if (back > out.size() || b.bad) return false;
                for (int k = 0; k < len; ++k) out.push_back(out[out.size() - back]);
            }
        } else {
            return false;  // dynamic codes (or the reserved type): the encoder never writes them
        }
        if (b.bad) return false;
    }
    return true;
}

uint32_t be32(const uint8_t* p) { return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3]; }

bool zlib_decode(const std::vector<uint8_t>& z, std::vector<uint8_t>& out) {
    if (z.size() < 6 || (z[0] & 0x0f) != 8 || ((z[0] << 8) | z[1]) % 31 != 0 || (z[1] & 0x20)) return false;
    if (!inflate_test(z.data() + 2, z.size() - 6, out)) return false;
    return adler_plain(out.data(), out.size()) == be32(z.data() + z.size() - 4);
}

struct Decoded {
    uint32_t width = 0, height = 0;
    std::vector<uint8_t> rgb;
    int filters_used[5] = {};
};

bool png_decode(const std::vector<uint8_t>& f, Decoded& img, std::string& why) {
    static const uint8_t sig[8] = {0x89, 'P', 'N', 'G', 13, 10, 26, 10};
    if (f.size() < 8 || std::memcmp(f.data(), sig, 8) != 0) return why = "signature", false;
    std::vector<uint8_t> z;
    bool ihdr = false, iend = false;
    for (size_t p = 8; p < f.size() && !iend;) {
        if (f.size() - p < 12) return why = "truncated chunk", false;
        const uint32_t len = be32(&f[p]);
        if (f.size() - p - 12 < len) return why = "chunk length", false;
        const std::string type((const char*)&f[p + 4], 4);
        if (crc_bitwise(&f[p + 4], len + 4) != be32(&f[p + 8 + len])) return why = "CRC of " + type, false;
        const uint8_t* data = &f[p + 8];
        if (type == "IHDR") {
            if (len != 13 || data[8] != 8 || data[9] != 2 || data[10] || data[11] || data[12])
                return why = "IHDR", false;
            img.width = be32(data);
            img.height = be32(data + 4);
            ihdr = true;
        } else if (type == "IDAT") {
            z.insert(z.end(), data, data + len);
        } else if (type == "IEND") {
            iend = true;
            if (p + 12 != f.size()) return why = "data after IEND", false;
        } else {
            return why = "unexpected chunk " + type, false;
        }
        p += 12 + len;
    }
    if (!ihdr || !iend) return why = "missing IHDR or IEND", false;
    std::vector<uint8_t> raw;
    if (!zlib_decode(z, raw)) return why = "zlib stream", false;
    const size_t stride = 3 * (size_t)img.width;
    if (raw.size() != (stride + 1) * img.height) return why = "decompressed size", false;
    img.rgb.assign(stride * img.height, 0);
    for (uint32_t y = 0; y < img.height; ++y) {
        const uint8_t type = raw[y * (stride + 1)];
        if (type > 4) return why = "filter type", false;
        img.filters_used[type]++;
        const uint8_t* src = &raw[y * (stride + 1) + 1];
        uint8_t* row = &img.rgb[y * stride];
        const uint8_t* up = y ? row - stride : nullptr;
        for (size_t i = 0; i < stride; ++i) {
            const int a = i >= 3 ? row[i - 3] : 0, b = up ? up[i] : 0, c = (up && i >= 3) ? up[i - 3] : 0;
            int pred = 0;
            if (type == 1) pred = a;
            if (type == 2) pred = b;
            if (type == 3) pred = (a + b) >> 1;
            if (type == 4) {
                const int pp = a + b - c, pa = std::abs(pp - a), pb = std::abs(pp - b), pc = std::abs(pp - c);
                pred = (pa <= pb && pa <= pc) ? a : pb <= pc ? b : c;
            }
            row[i] = (uint8_t)(src[i] + pred);
        }
    }
    return true;
}

// ---------------------------------------------------------------------------------------------
// Scenes.

// The camera of the coverage tests: P = [I | 0], so a point (u, v, 1) lands on pixel (u, v)
// exactly and a point (u z, v z, z) on the same pixel at depth z.
Camera identity_camera(uint32_t w, uint32_t h) {
    const double P[12] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};
    Camera c;
    std::string err;
    REQUIRE(dffd_render::make_camera(P, w, h, c, err));
    return c;
}

// K [R | -R C] looking from `eye` at `at`, with "up" roughly +y and the image's v down.
Camera look_at(const double eye[3], const double at[3], double focal, uint32_t w, uint32_t h) {
    double f[3] = {at[0] - eye[0], at[1] - eye[1], at[2] - eye[2]};
    const double fl = std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
    for (double& x : f) x /= fl;
    const double up[3] = {0, 1, 0};
    // right = f x up, down = f x right
    double r[3] = {f[1] * up[2] - f[2] * up[1], f[2] * up[0] - f[0] * up[2], f[0] * up[1] - f[1] * up[0]};
    const double rl = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    for (double& x : r) x /= rl;
    const double d[3] = {f[1] * r[2] - f[2] * r[1], f[2] * r[0] - f[0] * r[2], f[0] * r[1] - f[1] * r[0]};
    const double* R[3] = {r, d, f};
    const double cx = 0.5 * (w - 1.0), cy = 0.5 * (h - 1.0);
    double P[12];
    for (int i = 0; i < 3; ++i) {
        const double t = -(R[i][0] * eye[0] + R[i][1] * eye[1] + R[i][2] * eye[2]);
        for (int j = 0; j < 3; ++j) P[4 * i + j] = R[i][j];
        P[4 * i + 3] = t;
    }
    for (int j = 0; j < 4; ++j) {
        P[j] = focal * P[j] + cx * P[8 + j];
        P[4 + j] = focal * P[4 + j] + cy * P[8 + j];
    }
    Camera c;
    std::string err;
    REQUIRE(dffd_render::make_camera(P, w, h, c, err));
    return c;
}

std::vector<uint8_t> coverage(const Camera& cam, const std::vector<double>& xyz, const std::vector<uint32_t>& tri) {
    Framebuffer fb;
    const uint8_t bg[3] = {0, 0, 0};
    fb.reset(cam.width, cam.height, true, bg);
    dffd_render::RenderStyle st;
    st.shading = dffd_render::Shading::Unlit;
    dffd_render::draw_mesh(cam, xyz.data(), xyz.size() / 3, tri.data(), tri.size() / 3, nullptr, st, fb);
    std::vector<uint8_t> c(fb.inv_depth.size());
    for (size_t i = 0; i < c.size(); ++i) c[i] = fb.inv_depth[i] > 0;
    return c;
}

// The reference: integer vertices (units of 1/8 pixel), a pixel centre c is covered when
// c + (e, e^2) is strictly inside for small e > 0: for each edge function E (positive inside),
// E(c) > 0, or E(c) = 0 and its first non-zero derivative along (1, 0) then (0, 1) is positive.
bool reference_covered(const int64_t X[3], const int64_t Y[3], int64_t px, int64_t py) {
    const int64_t area = (X[1] - X[0]) * (Y[2] - Y[0]) - (Y[1] - Y[0]) * (X[2] - X[0]);
    if (area == 0) return false;
    const int s = area > 0 ? 1 : -1;
    for (int i = 0; i < 3; ++i) {
        const int a = (i + 1) % 3, b = (i + 2) % 3;
        const int64_t E = s * ((X[b] - X[a]) * (py - Y[a]) - (Y[b] - Y[a]) * (px - X[a]));
        const int64_t dEdx = s * -(Y[b] - Y[a]), dEdy = s * (X[b] - X[a]);
        if (E > 0) continue;
        if (E < 0) return false;
        if (dEdx > 0 || (dEdx == 0 && dEdy > 0)) continue;
        return false;
    }
    return true;
}

// A coordinate on the 1/8-pixel grid, on a whole pixel half of the time (ties on edges).
int64_t grid_coord(Rng& r, int lo, int hi) {
    const int64_t whole = lo + (int64_t)r.below((uint32_t)(hi - lo + 1));
    return r.uniform() < 0.5 ? 8 * whole : 8 * whole + (int64_t)r.below(8);
}

}  // namespace

TEST_CASE("a single triangle covers exactly the pixel centres of the fill convention") {
    const uint32_t W = 40, H = 30;
    const Camera cam = identity_camera(W, H);
    Rng r(7);
    size_t covered_total = 0, tie_triangles = 0;
    for (int trial = 0; trial < 1500; ++trial) {
        int64_t X[3], Y[3];
        for (int k = 0; k < 3; ++k) {
            X[k] = grid_coord(r, -6, 46);
            Y[k] = grid_coord(r, -6, 36);
        }
        if (trial % 10 == 0) {  // axis-aligned edges through pixel centres
            X[1] = X[0];
            Y[2] = Y[0];
        }
        if (trial % 97 == 0) {  // collinear: no area, no pixel
            X[2] = 2 * X[1] - X[0];
            Y[2] = 2 * Y[1] - Y[0];
        }
        std::vector<double> xyz;
        for (int k = 0; k < 3; ++k) xyz.insert(xyz.end(), {(double)X[k] / 8.0, (double)Y[k] / 8.0, 1.0});
        const std::vector<uint32_t> tri = {0, 1, 2};
        const std::vector<uint8_t> got = coverage(cam, xyz, tri);
        bool tie = false;
        for (uint32_t y = 0; y < H; ++y)
            for (uint32_t x = 0; x < W; ++x) {
                const bool want = reference_covered(X, Y, 8 * (int64_t)x, 8 * (int64_t)y);
                covered_total += want;
                for (int i = 0; i < 3; ++i) {
                    const int a = (i + 1) % 3, b = (i + 2) % 3;
                    tie =
                        tie || ((X[b] - X[a]) * (8 * (int64_t)y - Y[a]) - (Y[b] - Y[a]) * (8 * (int64_t)x - X[a])) == 0;
                }
                if (got[y * W + x] != want) {
                    CAPTURE(trial);
                    CAPTURE(x);
                    CAPTURE(y);
                    FAIL_CHECK("coverage differs from the reference for the triangle (1/8 px) ("
                               << X[0] << "," << Y[0] << ") (" << X[1] << "," << Y[1] << ") (" << X[2] << "," << Y[2]
                               << ")");
                    return;
                }
            }
        tie_triangles += tie;
    }
    // The family exercised the convention: many pixels, and many triangles with centres on edges.
    CHECK(covered_total > 100000);
    CHECK(tie_triangles > 300);
}

TEST_CASE("a jittered grid of triangles covers its rectangle's pixels exactly once") {
    const uint32_t W = 48, H = 40;
    const Camera cam = identity_camera(W, H);
    Rng r(11);
    // Corners (4, 3) and (44, 35) in pixels; 11 x 9 grid vertices 4 pixels apart, the inner
    // ones jittered by up to 1.5 pixels on the 1/8 grid (often onto pixel centres).
    const int nx = 11, ny = 9;
    std::vector<double> xyz;
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
            double x = 4 + 4 * i, y = 3 + 4 * j;
            if (i > 0 && i < nx - 1 && j > 0 && j < ny - 1) {
                x += ((double)r.below(25) - 12) / 8;
                y += ((double)r.below(25) - 12) / 8;
            }
            xyz.insert(xyz.end(), {x, y, 1.0});
        }
    std::vector<int> count(W * H, 0);
    int n_tri = 0;
    for (int j = 0; j + 1 < ny; ++j)
        for (int i = 0; i + 1 < nx; ++i) {
            const uint32_t a = (uint32_t)(j * nx + i), b = a + 1, c = a + nx + 1, d = a + nx;
            // Alternate the diagonal and the winding.
            const std::vector<std::vector<uint32_t>> tris =
                (i + j) % 2 ? std::vector<std::vector<uint32_t>>{{a, b, c}, {a, d, c}}
                            : std::vector<std::vector<uint32_t>>{{a, b, d}, {b, c, d}};
            for (const auto& t : tris) {
                const std::vector<uint8_t> cov = coverage(cam, xyz, t);
                for (size_t p = 0; p < cov.size(); ++p) count[p] += cov[p];
                ++n_tri;
            }
        }
    CHECK(n_tri == 2 * (nx - 1) * (ny - 1));
    int wrong = 0;
    for (uint32_t y = 0; y < H; ++y)
        for (uint32_t x = 0; x < W; ++x) {
            // The rectangle's left and top edges are in, its right and bottom edges out.
            const int want = (x >= 4 && x < 44 && y >= 3 && y < 35) ? 1 : 0;
            if (count[y * W + x] != want) ++wrong;
        }
    CHECK(wrong == 0);
}

TEST_CASE("a triangle crossing the camera plane is clipped: its pixels are those ray casting hits") {
    const uint32_t W = 64, H = 48;
    const Camera cam = identity_camera(W, H);
    Rng r(5);
    int checked = 0;
    for (int trial = 0; trial < 40; ++trial) {
        // Two vertices in front, one behind the camera (z < 0), generic positions.
        double V[3][3];
        for (int k = 0; k < 3; ++k) {
            const double z = k == 2 ? -0.5 - r.uniform() : 0.5 + 2 * r.uniform();
            V[k][0] = (-10 + 84 * r.uniform()) * std::fabs(z);
            V[k][1] = (-10 + 68 * r.uniform()) * std::fabs(z);
            V[k][2] = z;
        }
        std::vector<double> xyz;
        for (auto& v : V) xyz.insert(xyz.end(), v, v + 3);
        const std::vector<uint8_t> got = coverage(cam, xyz, {0, 1, 2});
        // Edge planes through the camera centre (the origin): n_k = V_a x V_b.
        double n[3][3];
        for (int k = 0; k < 3; ++k) {
            const double* a = V[(k + 1) % 3];
            const double* b = V[(k + 2) % 3];
            n[k][0] = a[1] * b[2] - a[2] * b[1];
            n[k][1] = a[2] * b[0] - a[0] * b[2];
            n[k][2] = a[0] * b[1] - a[1] * b[0];
        }
        int mismatches = 0;
        for (uint32_t y = 0; y < H; ++y)
            for (uint32_t x = 0; x < W; ++x) {
                // The ray (x, y, 1) t, t > 0, meets the triangle's plane inside the triangle.
                const double d[3] = {(double)x, (double)y, 1.0};
                const double e1[3] = {V[1][0] - V[0][0], V[1][1] - V[0][1], V[1][2] - V[0][2]};
                const double e2[3] = {V[2][0] - V[0][0], V[2][1] - V[0][1], V[2][2] - V[0][2]};
                const double pv[3] = {d[1] * e2[2] - d[2] * e2[1], d[2] * e2[0] - d[0] * e2[2],
                                      d[0] * e2[1] - d[1] * e2[0]};
                const double det = e1[0] * pv[0] + e1[1] * pv[1] + e1[2] * pv[2];
                const double tv[3] = {-V[0][0], -V[0][1], -V[0][2]};
                const double u = (tv[0] * pv[0] + tv[1] * pv[1] + tv[2] * pv[2]) / det;
                const double qv[3] = {tv[1] * e1[2] - tv[2] * e1[1], tv[2] * e1[0] - tv[0] * e1[2],
                                      tv[0] * e1[1] - tv[1] * e1[0]};
                const double v = (d[0] * qv[0] + d[1] * qv[1] + d[2] * qv[2]) / det;
                const double t = (e2[0] * qv[0] + e2[1] * qv[1] + e2[2] * qv[2]) / det;
                const bool hit = u >= 0 && v >= 0 && u + v <= 1 && t > 0;
                if (got[y * W + x] == hit) continue;
                // Allowed only for a centre within 0.01 pixel of an edge's line in the image
                // (the snapping to 1/256 pixel moves an edge by less than that).
                double nearest = 1e300;
                for (auto& nk : n)
                    nearest =
                        std::min(nearest, std::fabs(nk[0] * d[0] + nk[1] * d[1] + nk[2]) / std::hypot(nk[0], nk[1]));
                if (nearest > 0.01) ++mismatches;
            }
        CHECK(mismatches == 0);
        ++checked;
    }
    CHECK(checked == 40);
}

TEST_CASE("a near triangle hides a far one whatever the drawing order") {
    const uint32_t W = 48, H = 36;
    const Camera cam = identity_camera(W, H);
    // Near (depth 1) and far (depth 2) triangles overlapping in the image, and a third one that
    // passes through the near one's plane (depth 0.5 to 1.5 across it).
    const std::vector<double> xyz = {5,     5,     1, 30,     8,      1, 12,    25,     1,   // near
                                     2 * 8, 2 * 4, 2, 2 * 40, 2 * 20, 2, 2 * 4, 2 * 30, 2};  // far
    const std::vector<uint8_t> colors = {255, 0, 0, 255, 0, 0, 255, 0, 0, 0, 0, 255, 0, 0, 255, 0, 0, 255};
    dffd_render::RenderStyle st;
    st.shading = dffd_render::Shading::Unlit;
    const uint8_t bg[3] = {0, 0, 0};
    Framebuffer a, b;
    a.reset(W, H, true, bg);
    b.reset(W, H, true, bg);
    const std::vector<uint32_t> near_first = {0, 1, 2, 3, 4, 5}, far_first = {3, 4, 5, 0, 1, 2};
    dffd_render::draw_mesh(cam, xyz.data(), 6, near_first.data(), 2, colors.data(), st, a);
    dffd_render::draw_mesh(cam, xyz.data(), 6, far_first.data(), 2, colors.data(), st, b);
    CHECK(a.rgb == b.rgb);
    CHECK(a.inv_depth == b.inv_depth);
    const std::vector<uint8_t> cn = coverage(cam, xyz, {0, 1, 2}), cf = coverage(cam, xyz, {3, 4, 5});
    int both = 0, far_only = 0, wrong = 0;
    for (size_t p = 0; p < cn.size(); ++p) {
        const uint8_t* c = &a.rgb[3 * p];
        if (cn[p]) {
            both += cf[p];
            wrong += !(c[0] == 255 && c[2] == 0 && a.inv_depth[p] == 1.0f);
        } else if (cf[p]) {
            ++far_only;
            wrong += !(c[0] == 0 && c[2] == 255 && std::fabs(a.inv_depth[p] - 0.5f) < 1e-6f);
        }
    }
    CHECK(both > 50);
    CHECK(far_only > 50);
    CHECK(wrong == 0);

    // Interpenetration: a triangle at depth 1 (wide at the bottom) and a tilted one, depth 0.5 at
    // the top of the image to 3 at the bottom: the tilted one wins where its depth along the
    // pixel's ray is below 1, pixel by pixel.
    const std::vector<double> tilt = {24,       4,       1,   4,        32,      1,   44,       32,       1,
                                      -5 * 0.5, 2 * 0.5, 0.5, 50 * 0.5, 2 * 0.5, 0.5, 20 * 3.0, 34 * 3.0, 3.0};
    Framebuffer c;
    c.reset(W, H, true, bg);
    dffd_render::draw_mesh(cam, tilt.data(), 6, far_first.data(), 2, colors.data(), st, c);
    const std::vector<uint8_t> in_flat = coverage(cam, tilt, {0, 1, 2}), in_tilted = coverage(cam, tilt, {3, 4, 5});
    const double* A = &tilt[9];
    const double e1[3] = {tilt[12] - A[0], tilt[13] - A[1], tilt[14] - A[2]};
    const double e2[3] = {tilt[15] - A[0], tilt[16] - A[1], tilt[17] - A[2]};
    const double nrm[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    int front = 0, behind = 0;
    wrong = 0;
    for (uint32_t y = 0; y < H; ++y)
        for (uint32_t x = 0; x < W; ++x) {
            const size_t p = y * W + x;
            if (!in_flat[p] || !in_tilted[p]) continue;
            // The tilted plane n . (X - A) = 0 meets the ray (x, y, 1) t at t = n . A / n . (x, y, 1).
            const double z = (nrm[0] * A[0] + nrm[1] * A[1] + nrm[2] * A[2]) / (nrm[0] * x + nrm[1] * y + nrm[2]);
            if (std::fabs(z - 1.0) < 0.02) continue;  // too close to call at float depth
            const bool tilted_wins = z < 1.0;
            (tilted_wins ? front : behind)++;
            wrong += c.rgb[3 * p + 2] != (tilted_wins ? 255 : 0);
        }
    CHECK(front > 20);
    CHECK(behind > 20);
    CHECK(wrong == 0);
}

TEST_CASE("vertex colours interpolate, perspective-correctly, to within one level") {
    const uint32_t W = 64, H = 48;
    const Camera cam = identity_camera(W, H);
    dffd_render::RenderStyle st;
    st.shading = dffd_render::Shading::Unlit;
    const uint8_t bg[3] = {0, 0, 0};
    const std::vector<uint8_t> colors = {255, 0, 0, 0, 255, 0, 0, 0, 255};
    // Fronto-parallel (all at depth 1), then tilted (depths 1, 2 and 3).
    const double depth_sets[2][3] = {{1, 1, 1}, {1, 2, 3}};
    for (const auto& zs : depth_sets) {
        const double uv[3][2] = {{3.3, 4.1}, {60.2, 9.7}, {17.9, 45.4}};
        double V[3][3];
        std::vector<double> xyz;
        for (int k = 0; k < 3; ++k) {
            V[k][0] = uv[k][0] * zs[k];
            V[k][1] = uv[k][1] * zs[k];
            V[k][2] = zs[k];
            xyz.insert(xyz.end(), V[k], V[k] + 3);
        }
        Framebuffer fb;
        fb.reset(W, H, true, bg);
        const std::vector<uint32_t> tri = {0, 1, 2};
        dffd_render::draw_mesh(cam, xyz.data(), 3, tri.data(), 1, colors.data(), st, fb);
        int checked = 0, worst = 0;
        for (uint32_t y = 0; y < H; ++y)
            for (uint32_t x = 0; x < W; ++x) {
                const size_t p = y * W + x;
                if (!(fb.inv_depth[p] > 0)) continue;
                // The 3D point the pixel's ray hits: t (x, y, 1) = V0 + s (V1 - V0) + r (V2 - V0),
                // solved by Cramer's rule; its barycentrics weigh the colours.
                const double d[3] = {(double)x, (double)y, 1.0};
                double M[3][3];
                for (int i = 0; i < 3; ++i) {
                    M[i][0] = d[i];
                    M[i][1] = -(V[1][i] - V[0][i]);
                    M[i][2] = -(V[2][i] - V[0][i]);
                }
                auto det = [](const double A[3][3]) {
                    return A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) -
                           A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
                           A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]);
                };
                const double D = det(M);
                double sol[3];
                for (int c = 0; c < 3; ++c) {
                    double A[3][3];
                    std::memcpy(A, M, sizeof A);
                    for (int i = 0; i < 3; ++i) A[i][c] = V[0][i];
                    sol[c] = det(A) / D;
                }
                const double bary[3] = {1 - sol[1] - sol[2], sol[1], sol[2]};
                for (int c = 0; c < 3; ++c) {
                    const double want = 255.0 * bary[c];  // colour c is vertex c's channel
                    const int diff = (int)std::lround(std::fabs(fb.rgb[3 * p + c] - want));
                    worst = std::max(worst, diff);
                }
                ++checked;
            }
        CAPTURE(zs[2]);
        CHECK(checked > 800);
        CHECK(worst <= 1);
    }
}

TEST_CASE("data points are dots, depth-tested against the surface with the tolerance") {
    const uint32_t W = 40, H = 30;
    const Camera cam = identity_camera(W, H);
    const std::vector<double> xyz = {0, 0, 2, 200, 0, 2, 0, 200, 2};  // covers the image at depth 2
    const std::vector<uint32_t> tri = {0, 1, 2};
    const uint8_t bg[3] = {0, 0, 0}, red[3] = {255, 0, 0};
    Framebuffer fb;
    fb.reset(W, H, true, bg);
    dffd_render::RenderStyle st;
    st.shading = dffd_render::Shading::Unlit;
    dffd_render::draw_mesh(cam, xyz.data(), 3, tri.data(), 1, nullptr, st, fb);
    // In front (depth 1), within the tolerance behind (2.05), and behind (3), at pixels 5, 15, 25.
    const std::vector<double> pts = {5 * 1.0, 10 * 1.0, 1.0, 15 * 2.05, 10 * 2.05, 2.05, 25 * 3.0, 10 * 3.0, 3.0};
    CHECK(dffd_render::draw_points(cam, pts.data(), 3, 1.5, 0.1, red, fb) == 2);
    auto is_red = [&](uint32_t x, uint32_t y) {
        return fb.rgb[3 * (y * W + x)] == 255 && fb.rgb[3 * (y * W + x) + 1] == 0;
    };
    CHECK(is_red(5, 10));
    CHECK(is_red(6, 11));  // a dot, not a single pixel
    CHECK(is_red(15, 10));
    CHECK(!is_red(25, 10));
    CHECK(!is_red(8, 10));
}

TEST_CASE("cameras: any scale and sign of P, the centre, and the views of the head") {
    const double eye[3] = {1, 2, 10}, at[3] = {0, 0, 0};
    const Camera c = look_at(eye, at, 400, 320, 240);
    CHECK(std::fabs(c.centre[0] - 1) < 1e-12);
    CHECK(std::fabs(c.centre[2] - 10) < 1e-12);
    double P2[12];
    for (int k = 0; k < 12; ++k) P2[k] = -3.5 * c.P[k];
    Camera c2;
    std::string err;
    REQUIRE(dffd_render::make_camera(P2, 320, 240, c2, err));
    const double X[3] = {0.3, -0.2, 0.1};
    double u1, v1, d1, u2, v2, d2;
    REQUIRE(dffd_render::project(c, X, u1, v1, d1));
    REQUIRE(dffd_render::project(c2, X, u2, v2, d2));
    CHECK(std::fabs(u1 - u2) < 1e-9);
    CHECK(std::fabs(v1 - v2) < 1e-9);
    CHECK(std::fabs(d1 - d2) < 1e-12);
    const double to[3] = {X[0] - eye[0], X[1] - eye[1], X[2] - eye[2]};
    CHECK(std::fabs(d1 - (-(to[0] * eye[0] + to[1] * eye[1] + to[2] * eye[2]) / std::sqrt(105.0))) < 1e-9);
    const double singular[12] = {1, 0, 0, 0, 2, 0, 0, 0, 0, 0, 1, 0};
    CHECK(!dffd_render::make_camera(singular, 10, 10, c2, err));
    CHECK(err.find("singular") != std::string::npos);

    // The views frame the head and keep its documented orientation: faces -x, up +y, its left +z.
    dffd_io::Mesh head;
    REQUIRE(dffd_io::read_mesh(std::string(DFFD_DATA_DIR) + "/head_cgal.obj", head, err));
    double lo[3], hi[3];
    size_t top = 0, bottom = 0, nose = 0, back = 0, left = 0, right = 0;
    for (int k = 0; k < 3; ++k) lo[k] = hi[k] = head.xyz[k];
    for (size_t i = 0; i < head.vertex_count(); ++i) {
        const double* p = &head.xyz[3 * i];
        for (int k = 0; k < 3; ++k) {
            lo[k] = std::min(lo[k], p[k]);
            hi[k] = std::max(hi[k], p[k]);
        }
        if (p[1] > head.xyz[3 * top + 1]) top = i;
        if (p[1] < head.xyz[3 * bottom + 1]) bottom = i;
        if (p[0] < head.xyz[3 * nose]) nose = i;
        if (p[0] > head.xyz[3 * back]) back = i;
        if (p[2] > head.xyz[3 * left + 2]) left = i;
        if (p[2] < head.xyz[3 * right + 2]) right = i;
    }
    auto uv = [&](const Camera& cam, size_t i, double& u, double& v) {
        double dd;
        REQUIRE(dffd_render::project(cam, &head.xyz[3 * i], u, v, dd));
    };
    for (dffd_render::View view : {dffd_render::View::Front, dffd_render::View::Side, dffd_render::View::Top}) {
        const Camera vc = dffd_render::view_camera(view, lo, hi, 800, 600);
        for (int corner = 0; corner < 8; ++corner) {
            const double p[3] = {corner & 1 ? hi[0] : lo[0], corner & 2 ? hi[1] : lo[1], corner & 4 ? hi[2] : lo[2]};
            double u, v, dd;
            REQUIRE(dffd_render::project(vc, p, u, v, dd));
            CHECK(u > 0);
            CHECK(u < 799);
            CHECK(v > 0);
            CHECK(v < 599);
        }
        double ua, va, ub, vb;
        if (view == dffd_render::View::Front) {
            uv(vc, top, ua, va);
            uv(vc, bottom, ub, vb);
            CHECK(va < vb);  // the top of the head is up
            uv(vc, left, ua, va);
            uv(vc, right, ub, vb);
            CHECK(ua > ub);  // its left is on the image's right, as seen facing it
        } else if (view == dffd_render::View::Side) {
            uv(vc, top, ua, va);
            uv(vc, bottom, ub, vb);
            CHECK(va < vb);
            uv(vc, nose, ua, va);
            uv(vc, back, ub, vb);
            CHECK(ua < ub);  // the face looks to the image's left
        } else {
            uv(vc, nose, ua, va);
            uv(vc, back, ub, vb);
            CHECK(va < vb);  // the face is up
        }
    }
}

TEST_CASE("CRC-32 and Adler-32 against known values") {
    const char* s = "123456789";
    CHECK(dffd_io::crc32((const uint8_t*)s, 9) == 0xCBF43926u);
    CHECK(dffd_io::crc32((const uint8_t*)s + 4, 5, dffd_io::crc32((const uint8_t*)s, 4)) == 0xCBF43926u);
    CHECK(dffd_io::adler32((const uint8_t*)"Wikipedia", 9) == 0x11E60398u);
    Rng r(3);
    std::vector<uint8_t> big(200000);
    for (auto& b : big) b = (uint8_t)(r.next() >> 56);
    CHECK(dffd_io::crc32(big.data(), big.size()) == crc_bitwise(big.data(), big.size()));
    CHECK(dffd_io::adler32(big.data(), big.size()) == adler_plain(big.data(), big.size()));
    std::fill(big.begin(), big.end(), 0xff);  // the largest sums: the reduction's run length
    CHECK(dffd_io::adler32(big.data(), big.size()) == adler_plain(big.data(), big.size()));
}

TEST_CASE("zlib streams (stored and fixed codes) inflate back to the data") {
    Rng r(9);
    std::vector<std::vector<uint8_t>> inputs;
    inputs.push_back({});
    inputs.push_back({42});
    std::vector<uint8_t> rnd(150000), runs(300000), text;
    for (auto& b : rnd) b = (uint8_t)(r.next() >> 56);
    for (size_t i = 0; i < runs.size(); ++i) runs[i] = (uint8_t)((i / 1000) % 7 == 0 ? r.next() >> 60 : (i % 3) * 40);
    for (int k = 0; k < 3000; ++k) text.insert(text.end(), {'a', 'b', 'c', (uint8_t)('0' + k % 10), ' '});
    inputs.push_back(rnd);
    inputs.push_back(runs);
    inputs.push_back(text);
    for (size_t i = 0; i < inputs.size(); ++i)
        for (dffd_io::Deflate mode : {dffd_io::Deflate::Stored, dffd_io::Deflate::Fixed}) {
            CAPTURE(i);
            const std::vector<uint8_t> z = dffd_io::zlib_compress(inputs[i].data(), inputs[i].size(), mode);
            std::vector<uint8_t> back;
            REQUIRE(zlib_decode(z, back));
            CHECK(back == inputs[i]);
            if (mode == dffd_io::Deflate::Fixed && (i == 3 || i == 4)) CHECK(z.size() * 5 < inputs[i].size());
            if (i == 2) CHECK(z.size() <= inputs[i].size() + 5 * (inputs[i].size() / 65535 + 1) + 6);
        }
}

TEST_CASE("a rendered PNG reads back to the same pixels") {
    dffd_io::Mesh head;
    std::string err;
    REQUIRE(dffd_io::read_mesh(std::string(DFFD_DATA_DIR) + "/head_cgal.obj", head, err));
    double lo[3], hi[3];
    for (int k = 0; k < 3; ++k) lo[k] = hi[k] = head.xyz[k];
    for (size_t i = 0; i < head.xyz.size(); ++i) {
        lo[i % 3] = std::min(lo[i % 3], head.xyz[i]);
        hi[i % 3] = std::max(hi[i % 3], head.xyz[i]);
    }
    const Camera cam = dffd_render::view_camera(dffd_render::View::Front, lo, hi, 203, 151);  // odd sizes
    Framebuffer fb;
    const uint8_t bg[3] = {40, 44, 52};
    fb.reset(cam.width, cam.height, true, bg);
    dffd_render::RenderStyle st;
    st.wireframe = true;
    dffd_render::draw_mesh(cam, head.xyz.data(), head.vertex_count(), head.tri.data(), head.triangle_count(), nullptr, st,
                       fb);
    // And a noisy gradient, which the filters and the stored fallback meet differently.
    Rng r(1);
    std::vector<uint8_t> noisy(3 * 67 * 45);
    for (size_t i = 0; i < noisy.size(); ++i) noisy[i] = (uint8_t)((i % 201) + (r.next() >> 61));
    struct Case {
        uint32_t w, h;
        const uint8_t* rgb;
    } cases[] = {{cam.width, cam.height, fb.rgb.data()}, {67, 45, noisy.data()}};
    for (const Case& c : cases)
        for (dffd_io::Deflate mode : {dffd_io::Deflate::Stored, dffd_io::Deflate::Fixed}) {
            std::vector<uint8_t> file;
            REQUIRE(dffd_io::encode_png(c.w, c.h, c.rgb, mode, file, err));
            Decoded d;
            std::string why;
            REQUIRE_MESSAGE(png_decode(file, d, why), why);
            CHECK(d.width == c.w);
            CHECK(d.height == c.h);
            CHECK(std::memcmp(d.rgb.data(), c.rgb, 3 * (size_t)c.w * c.h) == 0);
            int kinds = 0;
            for (int f : d.filters_used) kinds += f > 0;
            CHECK(kinds >= 2);
        }
    std::vector<uint8_t> file;
    CHECK(!dffd_io::encode_png(0, 5, noisy.data(), dffd_io::Deflate::Fixed, file, err));
}

TEST_CASE("PGM and PPM, plain and raw, 8 and 16 bits; bad files named") {
    dffd_io::PnmImage im;
    std::string err;
    const std::string p3 = "P3\n# a comment\n2 2 # trailing comment\n15\n0 0 0  15 0 0\n0 15 0  1 2 3\n";
    REQUIRE(dffd_io::parse_pnm(p3.data(), p3.size(), "a.ppm", im, err));
    CHECK(im.width == 2);
    CHECK(im.channels == 3);
    CHECK(im.value(1, 0, 0) == 1.0);
    CHECK(std::fabs(im.value(1, 1, 2) - 3.0 / 15) < 1e-15);
    const std::string p2 = "P2 3 1 65535 0 32768 65535";
    REQUIRE(dffd_io::parse_pnm(p2.data(), p2.size(), "b.pgm", im, err));
    CHECK(im.channels == 1);
    CHECK(im.samples[1] == 32768);
    std::string p5 = "P5\n2 1\n65535\n";
    p5 += std::string("\x12\x34\xff\xff", 4);
    REQUIRE(dffd_io::parse_pnm(p5.data(), p5.size(), "c.pgm", im, err));
    CHECK(im.samples[0] == 0x1234);
    CHECK(im.samples[1] == 0xffff);
    std::string p6 = "P6 1 1 255\n";
    p6 += std::string("\x01\x02\x03", 3) + "trailing image data is ignored";
    REQUIRE(dffd_io::parse_pnm(p6.data(), p6.size(), "d.ppm", im, err));
    CHECK(im.samples == std::vector<uint16_t>{1, 2, 3});
    struct Bad {
        std::string text, pattern;
    } bad[] = {{"P7\n1 1 255\n", "e.pnm: not a PGM or PPM"},
               {"P6 2 2 255\n\x01\x02", "e.pnm: byte 11: the raster"},
               {"P2 2 1 10 3 11", "e.pnm:1: sample 11 above maxval 10"},
               {"P3 0 5 255\n", "is empty"},
               {"P2 2 x 10", "e.pnm:1: expected the height"},
               {"P5 1 1 70000\n\x01", "maxval 70000 out of range"},
               {"P2 40000 40000 255\n1", "too large"},
               {"P2 3 3 255\n1 2", "too short"},
               {std::string("P5 2 1 255\n\x01\xff", 13), ""}};
    for (const Bad& b : bad) {
        CAPTURE(b.text);
        const bool ok = dffd_io::parse_pnm(b.text.data(), b.text.size(), "e.pnm", im, err);
        if (b.pattern.empty()) {
            CHECK(ok);  // 255 is maxval itself: fine
            continue;
        }
        CHECK(!ok);
        CHECK_MESSAGE(err.find(b.pattern) != std::string::npos, err);
    }
}

TEST_CASE("PLY vertex colours: written, read back with the geometry, other types and orders") {
    dffd_io::Mesh m;
    m.xyz = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0.1, 0.2, -0.30000000000000004};
    m.tri = {0, 1, 2, 1, 3, 2};
    const std::vector<uint8_t> rgb = {255, 0, 1, 2, 128, 3, 4, 5, 254, 7, 8, 9};
    TempDir tmp;
    const std::string dir = tmp.dir.string();
    for (bool ascii : {false, true}) {
        const std::string path = dir + (ascii ? "/c_ascii.ply" : "/c_bin.ply");
        std::string err;
        dffd_io::Mesh coloured = m;
        coloured.attributes.rgb = rgb;
        REQUIRE(dffd_io::write_ply(path, coloured, ascii, err));
        dffd_io::Mesh back;
        REQUIRE_MESSAGE(dffd_io::read_mesh(path, back, err), err);
        CHECK(back.xyz == m.xyz);
        CHECK(back.tri == m.tri);
        CHECK(back.attributes.rgb.empty());  // not asked for
        dffd_io::ReadOptions with_colours;
        with_colours.vertex_colors = true;
        REQUIRE_MESSAGE(dffd_io::read_mesh(path, back, err, with_colours), err);
        CHECK(back.xyz == m.xyz);
        CHECK(back.attributes.rgb == rgb);
    }
    {
        // One colour short: refused before anything is written.
        dffd_io::Mesh bad = m;
        bad.attributes.rgb.assign(rgb.begin(), rgb.end() - 3);
        std::string err;
        CHECK_FALSE(dffd_io::write_ply(dir + "/short.ply", bad, false, err));
        CHECK(err == dir + "/short.ply: refusing to write: 9 colour bytes for 4 vertices (3 per vertex)");
        CHECK_FALSE(std::filesystem::exists(dir + "/short.ply"));
    }
    // Faces first, big-endian, float and ushort colours, an alpha property, an extra element.
    std::string f =
        "ply\nformat binary_big_endian 1.0\nelement face 1\nproperty list uchar int vertex_indices\nelement vertex 3\n"
        "property float x\nproperty float y\nproperty float z\nproperty float red\nproperty ushort green\n"
        "property uchar blue\nproperty uchar alpha\nelement extra 1\nproperty double v\nend_header\n";
    auto be = [&](uint64_t v, int n) {
        for (int k = n - 1; k >= 0; --k) f.push_back((char)((v >> (8 * k)) & 0xff));
    };
    auto bef = [&](float x) {
        uint32_t u;
        std::memcpy(&u, &x, 4);
        be(u, 4);
    };
    be(3, 1), be(0, 4), be(1, 4), be(2, 4);
    const float reds[3] = {0.0f, 0.5f, 2.0f};
    for (int i = 0; i < 3; ++i) {
        bef((float)i), bef(0), bef((float)(i * i));
        bef(reds[i]);
        be((uint64_t)(i * 32767), 2);
        be((uint64_t)(10 + i), 1);
        be(255, 1);
    }
    be(0, 8);
    dffd_io::ReadOptions with_colours;
    with_colours.vertex_colors = true;
    size_t n_formats = 0;
    const dffd_io::MeshFormat& ply = *dffd_io::mesh_formats(n_formats)[n_formats - 1];
    REQUIRE(std::string(ply.name) == "PLY");
    auto colours = [&](const std::string& text, const char* name, dffd_io::Mesh& out, std::string& e) {
        return dffd_io::parse_mesh(ply, text.data(), text.size(), name, with_colours, out, e);
    };
    dffd_io::Mesh got;
    std::string err;
    REQUIRE_MESSAGE(colours(f, "f.ply", got, err), err);
    CHECK(got.attributes.rgb == std::vector<uint8_t>{0, 0, 10, 128, 127, 11, 255, 255, 12});
    // No colours: has = false. A colour out of range: named.
    const std::string plain =
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n0 0 0\n";
    REQUIRE(colours(plain, "g.ply", got, err));
    CHECK(got.attributes.rgb.empty());
    const std::string over =
        "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
        "property float z\nproperty int red\nproperty int green\nproperty int blue\nend_header\n"
        "0 0 0 1 2 3\n0 0 0 1 256 3\n";
    CHECK(!colours(over, "h.ply", got, err));
    CHECK(err == "h.ply: vertex 1: colour 'green' value 256 out of range (0..255 expected)");
    CHECK(got.xyz.empty());
    // Without the option the same file reads (its colours are not looked at).
    REQUIRE(dffd_io::parse_mesh(ply, over.data(), over.size(), "h.ply", dffd_io::ReadOptions(), got, err));
    CHECK(got.vertex_count() == 2);
}

namespace {

// The texture scene: a back square z = 0, |x|, |y| <= 1 (21 x 21 vertices) and a front square
// z = 0.5, |x|, |y| <= 0.4 (9 x 9), both facing +z, each with its own known texture.
struct Scene {
    dffd_io::Mesh mesh;
    size_t n_back = 0;
};

void add_square(dffd_io::Mesh& m, double half, double z, int n) {
    const uint32_t first = (uint32_t)m.vertex_count();
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i)
            m.xyz.insert(m.xyz.end(), {-half + 2 * half * i / (n - 1), -half + 2 * half * j / (n - 1), z});
    for (int j = 0; j + 1 < n; ++j)
        for (int i = 0; i + 1 < n; ++i) {
            const uint32_t a = first + (uint32_t)(j * n + i), b = a + 1, c = a + (uint32_t)n + 1, d = a + (uint32_t)n;
            m.tri.insert(m.tri.end(), {a, b, c, a, c, d});  // counter-clockwise seen from +z
        }
}

void back_texture(double x, double y, double c[3]) {
    c[0] = 0.2 + 0.15 * (x + 1);
    c[1] = 0.3 + 0.2 * (y + 1);
    c[2] = 0.25 + 0.1 * x * y;
}

const double kFront[3] = {0.9, 0.15, 0.85};

// The image a camera takes of the scene, by ray casting, in 16 bits.
dffd_io::PnmImage shoot(const Camera& cam) {
    dffd_io::PnmImage im;
    im.width = cam.width;
    im.height = cam.height;
    im.channels = 3;
    im.maxval = 65535;
    im.samples.resize(3 * (size_t)im.width * im.height);
    // The ray of pixel (x, y): M^-1 (x, y, 1) from the centre, M the left 3x3 of P.
    const double* P = cam.P;
    const double M[9] = {P[0], P[1], P[2], P[4], P[5], P[6], P[8], P[9], P[10]};
    const double det =
        M[0] * (M[4] * M[8] - M[5] * M[7]) - M[1] * (M[3] * M[8] - M[5] * M[6]) + M[2] * (M[3] * M[7] - M[4] * M[6]);
    const double inv[9] = {
        (M[4] * M[8] - M[5] * M[7]) / det, (M[2] * M[7] - M[1] * M[8]) / det, (M[1] * M[5] - M[2] * M[4]) / det,
        (M[5] * M[6] - M[3] * M[8]) / det, (M[0] * M[8] - M[2] * M[6]) / det, (M[2] * M[3] - M[0] * M[5]) / det,
        (M[3] * M[7] - M[4] * M[6]) / det, (M[1] * M[6] - M[0] * M[7]) / det, (M[0] * M[4] - M[1] * M[3]) / det};
    for (uint32_t y = 0; y < im.height; ++y)
        for (uint32_t x = 0; x < im.width; ++x) {
            const double d[3] = {inv[0] * x + inv[1] * y + inv[2], inv[3] * x + inv[4] * y + inv[5],
                                 inv[6] * x + inv[7] * y + inv[8]};
            double c[3] = {0.05, 0.05, 0.6};  // background
            double best = 1e300;
            const double planes[2] = {0.5, 0.0}, halves[2] = {0.4, 1.0};
            for (int s = 0; s < 2; ++s) {
                const double t = (planes[s] - cam.centre[2]) / d[2];
                if (!(t > 0) || t >= best) continue;
                const double hx = cam.centre[0] + t * d[0], hy = cam.centre[1] + t * d[1];
                if (std::fabs(hx) > halves[s] || std::fabs(hy) > halves[s]) continue;
                best = t;
                if (s == 0)
                    std::memcpy(c, kFront, sizeof c);
                else
                    back_texture(hx, hy, c);
            }
            for (int k = 0; k < 3; ++k)
                im.samples[3 * ((size_t)y * im.width + x) + k] = (uint16_t)std::lround(65535 * c[k]);
        }
    return im;
}

// Whether the segment from back-square point X to the camera centre crosses the front square;
// `margin` > 0 widens the square, < 0 shrinks it.
bool blocked(const double X[3], const double C[3], double margin) {
    const double t = (0.5 - X[2]) / (C[2] - X[2]);
    if (!(t > 0 && t < 1)) return false;
    const double hx = X[0] + t * (C[0] - X[0]), hy = X[1] + t * (C[1] - X[1]);
    return std::fabs(hx) <= 0.4 + margin && std::fabs(hy) <= 0.4 + margin;
}

}  // namespace

TEST_CASE("texture: colours from two views of two squares, with occlusion") {
    dffd_io::Mesh m;
    add_square(m, 1.0, 0.0, 21);
    const size_t n_back = m.vertex_count();
    add_square(m, 0.4, 0.5, 9);
    const double eye1[3] = {0, 0, 5}, eye2[3] = {3, 0.5, 3.5}, at[3] = {0, 0, 0};
    const Camera c1 = look_at(eye1, at, 500, 400, 300), c2 = look_at(eye2, at, 500, 400, 300);
    dffd_render::TextureAccumulator acc(m, dffd_render::TextureOptions());
    const size_t seen1 = acc.add_view(c1, shoot(c1));
    const size_t seen2 = acc.add_view(c2, shoot(c2));
    CHECK(seen1 > 300);
    CHECK(seen2 > 300);
    const uint8_t fallback[3] = {128, 128, 128};
    std::vector<uint8_t> rgb;
    const size_t unseen = acc.finish(fallback, rgb);

    double worst = 0;
    int only_second = 0, hidden_both = 0, checked_visibility = 0, fallback_ok = 0;
    int ambiguous = 0;
    for (size_t i = 0; i < m.vertex_count(); ++i) {
        const double* X = &m.xyz[3 * i];
        const bool back = i < n_back;
        double want[3];
        if (back)
            back_texture(X[0], X[1], want);
        else
            std::memcpy(want, kFront, sizeof want);
        if (acc.seen(i)) {
            // Every colour taken is the vertex's own surface's: never the occluder's.
            for (int k = 0; k < 3; ++k) worst = std::max(worst, std::fabs(rgb[3 * i + k] / 255.0 - want[k]));
        } else {
            fallback_ok += rgb[3 * i] == 128 && rgb[3 * i + 1] == 128 && rgb[3 * i + 2] == 128;
        }
        // Visibility, where it is clear-cut: not on a square's rim (half its pixels show another
        // surface), nor within 0.03 (2-3 pixels) of the front square's silhouette.
        const bool rim = back ? (std::fabs(X[0]) > 0.99 || std::fabs(X[1]) > 0.99)
                              : (std::fabs(X[0]) > 0.39 || std::fabs(X[1]) > 0.39);
        if (rim) continue;
        bool clear = true, visible = false, vis1 = false;
        for (const Camera* c : {&c1, &c2}) {
            bool v = true;
            if (back) {
                const bool wide = blocked(X, c->centre, 0.03), narrow = blocked(X, c->centre, -0.03);
                if (wide != narrow) clear = false;
                v = !wide;
            }
            if (c == &c1) vis1 = v;
            visible = visible || v;
        }
        if (!clear) {
            ++ambiguous;
            continue;
        }
        ++checked_visibility;
        CHECK_MESSAGE(acc.seen(i) == visible, "vertex " << i << " at (" << X[0] << ", " << X[1] << ", " << X[2] << ")");
        if (back && visible && !vis1) ++only_second;
        if (!visible) ++hidden_both;
    }
    // The scene has back vertices hidden from the first camera that the second one colours, and
    // some hidden from both, which get the fallback and are counted.
    CHECK(only_second > 10);
    CHECK(hidden_both > 3);
    CHECK((int)unseen >= hidden_both);
    CHECK(fallback_ok == (int)unseen);
    CHECK(checked_visibility > 350);
    MESSAGE("texture: worst colour error " << worst * 255 << "/255 over the seen vertices; " << unseen << " unseen, "
                                           << ambiguous << " ambiguous");
    CHECK(worst <= 1.5 / 255);
}

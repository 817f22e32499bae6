// dffd file formats: PLY vertex colours, reader and writer. See ply_color.h.
#include "ply_color.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <new>

#include "dffd/platform.h"

namespace dffd_io {

namespace {

enum class Ty { I8, U8, I16, U16, I32, U32, F32, F64, Bad };

Ty type_of(const std::string& s) {
    static const struct {
        const char* name;
        Ty type;
    } names[] = {{"char", Ty::I8},   {"int8", Ty::I8},     {"uchar", Ty::U8},   {"uint8", Ty::U8},
                 {"short", Ty::I16}, {"int16", Ty::I16},   {"ushort", Ty::U16}, {"uint16", Ty::U16},
                 {"int", Ty::I32},   {"int32", Ty::I32},   {"uint", Ty::U32},   {"uint32", Ty::U32},
                 {"float", Ty::F32}, {"float32", Ty::F32}, {"double", Ty::F64}, {"float64", Ty::F64}};
    for (const auto& n : names)
        if (s == n.name) return n.type;
    return Ty::Bad;
}

size_t type_size(Ty t) {
    switch (t) {
        case Ty::I8:
        case Ty::U8:
            return 1;
        case Ty::I16:
        case Ty::U16:
            return 2;
        case Ty::I32:
        case Ty::U32:
        case Ty::F32:
            return 4;
        default:
            return 8;
    }
}

struct Prop {
    std::string name;
    bool list = false;
    Ty type = Ty::U8, count = Ty::U8;
};

struct Elem {
    std::string name;
    uint64_t count = 0;
    std::vector<Prop> props;
};

// One value of a binary file, as a double (every PLY type fits one exactly, but 64-bit ones,
// which PLY does not have).
double load(const unsigned char* p, Ty t, bool big) {
    const size_t n = type_size(t);
    uint64_t u = 0;
    for (size_t i = 0; i < n; ++i) u = (u << 8) | p[big ? i : n - 1 - i];
    switch (t) {
        case Ty::I8:
            return (double)(int8_t)(uint8_t)u;
        case Ty::I16:
            return (double)(int16_t)(uint16_t)u;
        case Ty::I32:
            return (double)(int32_t)(uint32_t)u;
        case Ty::F32: {
            const uint32_t b = (uint32_t)u;
            float f;
            std::memcpy(&f, &b, 4);
            return (double)f;
        }
        case Ty::F64: {
            double d;
            std::memcpy(&d, &u, 8);
            return d;
        }
        default:
            return (double)u;
    }
}

// A colour value of type t to 0..255; false when it is out of the type's colour range.
bool colour_byte(double v, Ty t, uint8_t& out) {
    if (t == Ty::F32 || t == Ty::F64) {
        if (std::isnan(v)) return false;
        const double c = v < 0 ? 0 : v > 1 ? 1 : v;
        out = (uint8_t)std::lround(c * 255.0);
        return true;
    }
    if (t == Ty::U16) {
        out = (uint8_t)std::lround(v / 257.0);  // 65535 / 255 = 257
        return true;
    }
    if (!(v >= 0 && v <= 255)) return false;
    out = (uint8_t)v;
    return true;
}

bool ws(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f'; }

bool parse_impl(const char* d, size_t n, const std::string& name, std::vector<uint8_t>& rgb, bool& has,
                std::string& err) {
    // Header: one statement per line.
    size_t p = 0, line = 0;
    if (n >= 3 && (unsigned char)d[0] == 0xEF && (unsigned char)d[1] == 0xBB && (unsigned char)d[2] == 0xBF) p = 3;
    int fmt = -1;  // 0 ascii, 1 little-endian, 2 big-endian
    std::vector<Elem> elems;
    bool ended = false;
    auto at = [&](const std::string& what) {
        err = name + ":" + std::to_string(line) + ": " + what;
        return false;
    };
    while (p < n && !ended) {
        ++line;
        size_t eol = p;
        while (eol < n && d[eol] != '\n') ++eol;
        std::vector<std::string> tok;
        for (size_t i = p; i < eol;) {
            while (i < eol && ws(d[i])) ++i;
            size_t j = i;
            while (j < eol && !ws(d[j])) ++j;
            if (j > i) tok.emplace_back(d + i, j - i);
            i = j;
        }
        p = eol < n ? eol + 1 : n;
        if (line == 1) {
            if (tok.size() != 1 || tok[0] != "ply") return at("not a PLY file (the first line must be 'ply')");
            continue;
        }
        if (tok.empty() || tok[0] == "comment" || tok[0] == "obj_info") continue;
        if (tok[0] == "end_header") {
            ended = true;
        } else if (tok[0] == "format") {
            if (tok.size() != 3 || tok[2] != "1.0") return at("expected 'format <kind> 1.0'");
            fmt = tok[1] == "ascii" ? 0 : tok[1] == "binary_little_endian" ? 1 : tok[1] == "binary_big_endian" ? 2 : -1;
            if (fmt < 0) return at("unknown PLY format '" + tok[1] + "'");
        } else if (tok[0] == "element") {
            uint64_t c = 0;
            if (tok.size() != 3 ||
                std::from_chars(tok[2].data(), tok[2].data() + tok[2].size(), c).ptr != tok[2].data() + tok[2].size())
                return at("expected 'element <name> <count>'");
            elems.push_back({tok[1], c, {}});
        } else if (tok[0] == "property") {
            if (elems.empty()) return at("property before any element");
            Prop pr;
            if (tok.size() == 5 && tok[1] == "list") {
                pr.list = true;
                pr.count = type_of(tok[2]);
                pr.type = type_of(tok[3]);
                pr.name = tok[4];
                if (pr.count == Ty::Bad || pr.type == Ty::Bad || pr.count == Ty::F32 || pr.count == Ty::F64)
                    return at("bad list property types");
            } else if (tok.size() == 3) {
                pr.type = type_of(tok[1]);
                pr.name = tok[2];
                if (pr.type == Ty::Bad) return at("unknown type '" + tok[1] + "'");
            } else {
                return at("expected 'property <type> <name>'");
            }
            elems.back().props.push_back(pr);
        } else {
            return at("unknown header keyword '" + tok[0] + "'");
        }
    }
    if (!ended) return at("header has no 'end_header' (file truncated?)");
    if (fmt < 0) return at("header has no 'format' line");
    int vi = -1, ci[3] = {-1, -1, -1};
    for (size_t e = 0; e < elems.size(); ++e)
        if (elems[e].name == "vertex") vi = (int)e;
    if (vi < 0) return at("no 'vertex' element");
    static const char* const kNames[3] = {"red", "green", "blue"};
    const Elem& ve = elems[(size_t)vi];
    for (size_t j = 0; j < ve.props.size(); ++j)
        for (int c = 0; c < 3; ++c)
            if (ve.props[j].name == kNames[c]) {
                if (ve.props[j].list) return at(std::string("vertex property '") + kNames[c] + "' is a list");
                ci[c] = (int)j;
            }
    has = ci[0] >= 0 && ci[1] >= 0 && ci[2] >= 0;
    if (!has) return true;
    // Each vertex takes at least one byte of data: a count beyond the data cannot be allocated for.
    if (ve.count > n - p) {
        err = name + ": element 'vertex' declares " + std::to_string(ve.count) + " vertices, more than the data holds";
        return false;
    }
    rgb.assign(3 * (size_t)ve.count, 0);
    auto vertex_fail = [&](uint64_t i, const std::string& what) {
        err = name + ": vertex " + std::to_string(i) + ": " + what;
        return false;
    };
    const bool big = fmt == 2;
    for (size_t e = 0; e < elems.size(); ++e) {
        const Elem& el = elems[e];
        const bool is_vertex = (int)e == vi;
        for (uint64_t i = 0; i < el.count; ++i) {
            for (size_t j = 0; j < el.props.size(); ++j) {
                const Prop& pr = el.props[j];
                uint64_t items = 1;
                double v = 0;
                if (fmt == 0) {
                    // ascii: whitespace-separated numbers (meshio has checked the line structure).
                    auto next = [&](double& out) {
                        while (p < n && ws(d[p])) ++p;
                        size_t q = p;
                        while (q < n && !ws(d[q])) ++q;
                        const char* b = d + p;
                        if (q < n && *b == '+') ++b;
                        const auto r = std::from_chars(b, d + q, out);
                        const bool ok = q > p && r.ec == std::errc() && r.ptr == d + q;
                        p = q;
                        return ok;
                    };
                    if (pr.list) {
                        double c = 0;
                        if (!next(c) || !(c >= 0) || c != std::floor(c))
                            return vertex_fail(i, "bad list count in element '" + el.name + "'");
                        for (double k = 0; k < c; ++k)
                            if (!next(v)) return vertex_fail(i, "bad list item in element '" + el.name + "'");
                        continue;
                    }
                    if (!next(v)) return vertex_fail(i, "bad value for '" + pr.name + "' in element '" + el.name + "'");
                } else {
                    if (pr.list) {
                        const size_t cs = type_size(pr.count);
                        if (n - p < cs) return vertex_fail(i, "file truncated in element '" + el.name + "'");
                        const double c = load((const unsigned char*)d + p, pr.count, big);
                        p += cs;
                        if (!(c >= 0)) return vertex_fail(i, "negative list count in element '" + el.name + "'");
                        items = (uint64_t)c;
                        const size_t is = type_size(pr.type);
                        if (items > (n - p) / is) return vertex_fail(i, "file truncated in element '" + el.name + "'");
                        p += (size_t)items * is;
                        continue;
                    }
                    const size_t s = type_size(pr.type);
                    if (n - p < s) return vertex_fail(i, "file truncated in element '" + el.name + "'");
                    v = load((const unsigned char*)d + p, pr.type, big);
                    p += s;
                }
                if (!is_vertex) continue;
                for (int c = 0; c < 3; ++c)
                    if ((int)j == ci[c] && !colour_byte(v, pr.type, rgb[3 * (size_t)i + (size_t)c])) {
                        char shown[32];
                        std::snprintf(shown, sizeof shown, "%.9g", v);
                        return vertex_fail(i, std::string("colour '") + kNames[c] + "' value " + shown +
                                                  (pr.type == Ty::F32 || pr.type == Ty::F64
                                                       ? " is not a number (0..1 expected)"
                                                       : " out of range (0..255 expected)"));
                    }
            }
        }
    }
    return true;
}

void put_le(std::string& s, uint64_t v, int bytes) {
    for (int k = 0; k < bytes; ++k) s.push_back((char)((v >> (8 * k)) & 0xff));
}

void put_num(std::string& s, double v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    s.append(buf, (size_t)(r.ptr - buf));
}

}  // namespace

bool parse_ply_colors(const char* data, size_t size, const std::string& name, std::vector<uint8_t>& rgb, bool& has,
                      std::string& err) {
    rgb.clear();
    has = false;
    bool ok = false;
    try {
        ok = parse_impl(data ? data : "", data ? size : 0, name, rgb, has, err);
    } catch (const std::bad_alloc&) {
        err = name + ": out of memory while reading";
    }
    if (!ok) {
        rgb.clear();
        has = false;
    }
    return ok;
}

bool read_ply_colors(const std::string& path, std::vector<uint8_t>& rgb, bool& has, std::string& err) {
    unsigned char* data = nullptr;
    size_t size = 0;
    char e[256];
    if (dffd_platform_read_file(path.c_str(), &data, &size, e, sizeof e) != 0) {
        err = path + ": " + e;
        return false;
    }
    const bool ok = parse_ply_colors((const char*)data, size, path, rgb, has, err);
    dffd_platform_free(data);
    return ok;
}

bool write_ply_colored(const std::string& path, const Mesh& m, const std::vector<uint8_t>& rgb, bool ascii,
                       std::string& err) {
    const size_t nv = m.vertex_count(), nt = m.triangle_count();
    if (nv == 0 || m.xyz.size() != 3 * nv || m.tri.size() != 3 * nt || rgb.size() != 3 * nv) {
        err = path + ": nothing to write (no vertices, or the colours do not match the vertices)";
        return false;
    }
    for (double v : m.xyz)
        if (!std::isfinite(v)) {
            err = path + ": refusing to write a non-finite coordinate";
            return false;
        }
    for (uint32_t i : m.tri)
        if (i >= nv) {
            err = path + ": refusing to write a face index out of range";
            return false;
        }
    std::string s = "ply\nformat ";
    s += ascii ? "ascii" : "binary_little_endian";
    s += " 1.0\ncomment dffd: per-vertex colours\nelement vertex " + std::to_string(nv) +
         "\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\nproperty uchar green\n"
         "property uchar blue\nelement face " +
         std::to_string(nt) + "\nproperty list uchar uint vertex_indices\nend_header\n";
    for (size_t i = 0; i < nv; ++i) {
        for (int k = 0; k < 3; ++k) {
            const double v = m.xyz[3 * i + (size_t)k];
            if (ascii) {
                if (k) s += ' ';
                put_num(s, v);
            } else {
                uint64_t bits;
                std::memcpy(&bits, &v, 8);
                put_le(s, bits, 8);
            }
        }
        for (int k = 0; k < 3; ++k) {
            const uint8_t c = rgb[3 * i + (size_t)k];
            if (ascii)
                s += ' ' + std::to_string(c);
            else
                s.push_back((char)c);
        }
        if (ascii) s += '\n';
    }
    for (size_t t = 0; t < nt; ++t) {
        if (ascii)
            s += '3';
        else
            s.push_back((char)3);
        for (int k = 0; k < 3; ++k) {
            const uint32_t v = m.tri[3 * t + (size_t)k];
            if (ascii)
                s += ' ' + std::to_string(v);
            else
                put_le(s, v, 4);
        }
        if (ascii) s += '\n';
    }
    char e[256];
    if (dffd_platform_write_file(path.c_str(), s.data(), s.size(), e, sizeof e) != 0) {
        err = path + ": " + e;
        return false;
    }
    return true;
}

}  // namespace dffd_io

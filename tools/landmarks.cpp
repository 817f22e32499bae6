// dffd file formats for alignment and 2D observations (see landmarks.h).
#include "landmarks.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>

#include "dffd/platform.h"

namespace dffd_io {

namespace {

// One line's tokens, comments stripped.
struct Line {
    size_t number = 0;
    std::vector<std::string> tokens;
};

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// Splits the text into lines of tokens; calls `each(line)` for every line with tokens.
// Returns false with err set on a control byte.
template <class Each>
bool for_each_line(const char* data, size_t size, const std::string& name, std::string& err, Each each) {
    const char* p = data;
    const char* end = data + size;
    if (size >= 3 && (unsigned char)p[0] == 0xEF && (unsigned char)p[1] == 0xBB && (unsigned char)p[2] == 0xBF) p += 3;
    size_t number = 0;
    while (p < end) {
        const char* eol = (const char*)std::memchr(p, '\n', (size_t)(end - p));
        if (!eol) eol = end;
        ++number;
        Line line;
        line.number = number;
        const char* q = p;
        while (q < eol) {
            if (*q == '#') break;
            if (is_space(*q)) {
                ++q;
                continue;
            }
            if ((unsigned char)*q < 0x20 || *q == 0x7f) {
                err = name + ":" + std::to_string(number) + ": unexpected control byte";
                return false;
            }
            const char* t = q;
            while (q < eol && !is_space(*q) && *q != '#' && !((unsigned char)*q < 0x20 || *q == 0x7f)) ++q;
            line.tokens.emplace_back(t, (size_t)(q - t));
        }
        p = eol + 1;
        if (line.tokens.empty()) continue;
        if (!each(line)) return false;
    }
    return true;
}

// For a decimal token that from_chars matched whole but found out of range: true if its magnitude
// is below 1 (an underflow), false if it overflows. The exponent's sign alone does not tell:
// "1" and 400 zeros then "e-10" overflows, "0." and 400 zeros then "1e10" underflows. The rule
// is meshio's (tools/meshio.cpp): the decimal exponent of the first significant digit.
bool magnitude_below_one(const char* s, const char* e) {
    if (s < e && *s == '-') ++s;
    long long int_digits = 0, frac_pos = 0, lead = 0;
    bool frac = false, found = false;
    for (; s < e && *s != 'e' && *s != 'E'; ++s) {
        if (*s == '.') {
            frac = true;
        } else if (!frac) {
            if (int_digits > 0 || *s != '0') ++int_digits;
        } else {
            ++frac_pos;
            if (!found && *s != '0') {
                found = true;
                lead = -frac_pos;
            }
        }
    }
    if (int_digits > 0) lead = int_digits - 1;
    long long ex = 0;
    bool neg = false;
    if (s < e) {
        ++s;
        if (s < e && (*s == '-' || *s == '+')) neg = *s++ == '-';
        for (; s < e && *s >= '0' && *s <= '9'; ++s)
            if (ex < 1000000000) ex = ex * 10 + (*s - '0');
    }
    return lead + (neg ? -ex : ex) < 0;
}

bool to_double(const std::string& s, double& out) {
    if (s.empty()) return false;
    const char* b = s.data();
    const char* e = b + s.size();
    if (*b == '+') {
        ++b;
        if (b < e && *b == '-') return false;  // from_chars would take "+-5" for -5
    }
    const auto r = std::from_chars(b, e, out);
    if (r.ec == std::errc::result_out_of_range && r.ptr == e) {
        // Underflow reads as a signed zero, as in meshio; overflow is an error.
        if (magnitude_below_one(b, e)) {
            out = (*b == '-') ? -0.0 : 0.0;
            return true;
        }
        return false;
    }
    return r.ec == std::errc() && r.ptr == e && std::isfinite(out);
}

bool to_u32(const std::string& s, uint32_t& out) {
    if (s.empty()) return false;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

std::string at(const std::string& name, size_t line) { return name + ":" + std::to_string(line) + ": "; }

bool read_whole(const std::string& path, std::string& text, std::string& err) {
    unsigned char* data = nullptr;
    size_t size = 0;
    char e[256];
    if (dffd_platform_read_file(path.c_str(), &data, &size, e, sizeof e) != 0) {
        err = path + ": " + e;
        return false;
    }
    text.assign((const char*)data, size);
    dffd_platform_free(data);
    return true;
}

// ---------------------------------------------------------------------------------------------
// A minimal, strict XML scanner for the .pp files.
struct Xml {
    const char* p;
    const char* end;
    const std::string& name;
    std::string& err;
    size_t line = 1;

    bool fail(const std::string& what) {
        err = at(name, line) + what;
        return false;
    }
    void advance(size_t k) {
        for (size_t i = 0; i < k && p < end; ++i, ++p)
            if (*p == '\n') ++line;
    }
    bool starts(const char* s) const {
        const size_t n = std::strlen(s);
        return (size_t)(end - p) >= n && std::memcmp(p, s, n) == 0;
    }
    // Skips to just after `close`; false if the file ends first.
    bool skip_past(const char* close) {
        while (p < end && !starts(close)) advance(1);
        if (p >= end) return false;
        advance(std::strlen(close));
        return true;
    }
    void skip_space() {
        while (p < end && (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n')) advance(1);
    }
    static bool name_char(char c) {
        return std::isalnum((unsigned char)c) || c == '_' || c == '-' || c == '.' || c == ':' || (unsigned char)c >= 0x80;
    }
    bool read_name(std::string& out) {
        const char* b = p;
        while (p < end && name_char(*p)) advance(1);
        out.assign(b, (size_t)(p - b));
        return !out.empty();
    }
    // Decodes the entities of an attribute value.
    bool decode(const std::string& raw, std::string& out, size_t at_line) {
        out.clear();
        for (size_t i = 0; i < raw.size(); ++i) {
            if (raw[i] != '&') {
                out += raw[i];
                continue;
            }
            const size_t semi = raw.find(';', i);
            if (semi == std::string::npos) {
                line = at_line;
                return fail("'&' without ';' in an attribute value");
            }
            const std::string ent = raw.substr(i + 1, semi - i - 1);
            if (ent == "lt") out += '<';
            else if (ent == "gt") out += '>';
            else if (ent == "amp") out += '&';
            else if (ent == "quot") out += '"';
            else if (ent == "apos") out += '\'';
            else if (ent.size() > 1 && ent[0] == '#') {
                uint32_t cp = 0;
                const bool hex = ent[1] == 'x' || ent[1] == 'X';
                const char* b = ent.data() + (hex ? 2 : 1);
                const char* e = ent.data() + ent.size();
                const auto r = std::from_chars(b, e, cp, hex ? 16 : 10);
                if (r.ec != std::errc() || r.ptr != e || b == e || cp == 0 || cp > 0x10FFFF ||
                    (cp >= 0xD800 && cp <= 0xDFFF)) {
                    line = at_line;
                    return fail("bad character reference '&" + ent + ";'");
                }
                if (cp < 0x80) {
                    out += (char)cp;
                } else if (cp < 0x800) {
                    out += (char)(0xC0 | (cp >> 6));
                    out += (char)(0x80 | (cp & 0x3F));
                } else if (cp < 0x10000) {
                    out += (char)(0xE0 | (cp >> 12));
                    out += (char)(0x80 | ((cp >> 6) & 0x3F));
                    out += (char)(0x80 | (cp & 0x3F));
                } else {
                    out += (char)(0xF0 | (cp >> 18));
                    out += (char)(0x80 | ((cp >> 12) & 0x3F));
                    out += (char)(0x80 | ((cp >> 6) & 0x3F));
                    out += (char)(0x80 | (cp & 0x3F));
                }
            } else {
                line = at_line;
                return fail("unknown entity '&" + ent + ";'");
            }
            i = semi;
        }
        return true;
    }
};

struct Attribute {
    std::string name, value;
};

bool point_from(Xml& x, const std::vector<Attribute>& attrs, size_t tag_line, PickedPoint& pt) {
    bool has[4] = {false, false, false, false};
    pt.active = true;
    pt.line = tag_line;
    for (const Attribute& a : attrs) {
        int k = a.name == "x" ? 0 : a.name == "y" ? 1 : a.name == "z" ? 2 : -1;
        if (k >= 0) {
            if (!to_double(a.value, pt.xyz[k])) {
                x.line = tag_line;
                return x.fail("point: " + a.name + "=\"" + a.value + "\" is not a finite number");
            }
            has[k] = true;
        } else if (a.name == "name") {
            pt.name = a.value;
            has[3] = true;
        } else if (a.name == "active") {
            if (a.value == "1" || a.value == "true")
                pt.active = true;
            else if (a.value == "0" || a.value == "false")
                pt.active = false;
            else {
                x.line = tag_line;
                return x.fail("point: active=\"" + a.value + "\" is not 0 or 1");
            }
        }
    }
    static const char* kNames[4] = {"x", "y", "z", "name"};
    for (int k = 0; k < 4; ++k) {
        if (!has[k]) {
            x.line = tag_line;
            return x.fail(std::string("point without a '") + kNames[k] + "' attribute");
        }
    }
    return true;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
bool parse_landmarks3d(const char* data, size_t size, const std::string& name, std::vector<Landmark3d>& out,
                       std::string& err) {
    out.clear();
    const bool ok = for_each_line(data, size, name, err, [&](const Line& l) {
        Landmark3d m;
        m.line = l.number;
        if (l.tokens.size() != 4) {
            err = at(name, l.number) + "expected 'k x y z' (4 values), got " + std::to_string(l.tokens.size());
            return false;
        }
        if (!to_u32(l.tokens[0], m.vertex)) {
            err = at(name, l.number) + "'" + l.tokens[0] + "' is not a vertex index";
            return false;
        }
        for (int k = 0; k < 3; ++k) {
            if (!to_double(l.tokens[1 + k], m.xyz[k])) {
                err = at(name, l.number) + "'" + l.tokens[1 + k] + "' is not a finite number";
                return false;
            }
        }
        out.push_back(m);
        return true;
    });
    if (!ok) out.clear();
    return ok;
}

bool parse_observations2d(const char* data, size_t size, const std::string& name,
                          std::vector<Observation2d>& out, std::string& err) {
    out.clear();
    const bool ok = for_each_line(data, size, name, err, [&](const Line& l) {
        Observation2d o;
        o.line = l.number;
        if (l.tokens.size() != 4) {
            err = at(name, l.number) + "expected 'k c u v' (4 values), got " + std::to_string(l.tokens.size());
            return false;
        }
        if (!to_u32(l.tokens[0], o.vertex)) {
            err = at(name, l.number) + "'" + l.tokens[0] + "' is not a vertex index";
            return false;
        }
        if (!to_u32(l.tokens[1], o.camera)) {
            err = at(name, l.number) + "'" + l.tokens[1] + "' is not a camera index";
            return false;
        }
        if (!to_double(l.tokens[2], o.u) || !to_double(l.tokens[3], o.v)) {
            err = at(name, l.number) + "pixel coordinates must be finite numbers";
            return false;
        }
        out.push_back(o);
        return true;
    });
    if (!ok) out.clear();
    return ok;
}

bool parse_cameras(const char* data, size_t size, const std::string& name, std::vector<double>& cameras,
                   std::string& err) {
    cameras.clear();
    const bool ok = for_each_line(data, size, name, err, [&](const Line& l) {
        if (l.tokens.size() != 12) {
            err = at(name, l.number) + "a camera is 12 numbers (a 3x4 matrix, row-major), got " +
                  std::to_string(l.tokens.size());
            return false;
        }
        double P[12];
        for (int k = 0; k < 12; ++k) {
            if (!to_double(l.tokens[k], P[k])) {
                err = at(name, l.number) + "'" + l.tokens[k] + "' is not a finite number";
                return false;
            }
        }
        const double det = P[0] * (P[5] * P[10] - P[6] * P[9]) - P[1] * (P[4] * P[10] - P[6] * P[8]) +
                           P[2] * (P[4] * P[9] - P[5] * P[8]);
        double f2 = 0;
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) f2 += P[4 * i + j] * P[4 * i + j];
        const double f = std::sqrt(f2);
        if (!(std::fabs(det) > 1e-12 * f * f * f)) {
            err = at(name, l.number) + "the camera's left 3x3 is singular (not a finite projective camera)";
            return false;
        }
        cameras.insert(cameras.end(), P, P + 12);
        return true;
    });
    if (ok && cameras.empty()) {
        err = name + ": no cameras";
        return false;
    }
    if (!ok) cameras.clear();
    return ok;
}

// parse_pp without the clean-up on failure.
static bool parse_pp_elements(const char* data, size_t size, const std::string& name, std::vector<PickedPoint>& out,
                              std::string& err) {
    out.clear();
    Xml x{data, data + size, name, err};
    if (size >= 3 && (unsigned char)data[0] == 0xEF && (unsigned char)data[1] == 0xBB && (unsigned char)data[2] == 0xBF)
        x.p += 3;
    std::vector<std::string> open;
    std::string root;
    bool root_closed = false;
    while (x.p < x.end) {
        if (*x.p != '<') {
            if (*x.p == '\0') return x.fail("unexpected NUL byte");
            if (open.empty() && !(*x.p == ' ' || *x.p == '\t' || *x.p == '\r' || *x.p == '\n'))
                return x.fail("text outside the root element (not an XML picked-points file)");
            x.advance(1);
            continue;
        }
        const size_t tag_line = x.line;
        if (x.starts("<!--")) {
            if (!x.skip_past("-->")) {
                x.line = tag_line;
                return x.fail("unterminated comment");
            }
            continue;
        }
        if (x.starts("<?")) {
            if (!x.skip_past("?>")) {
                x.line = tag_line;
                return x.fail("unterminated processing instruction");
            }
            continue;
        }
        if (x.starts("<![CDATA[")) {
            if (open.empty()) return x.fail("CDATA outside the root element");
            if (!x.skip_past("]]>")) {
                x.line = tag_line;
                return x.fail("unterminated CDATA section");
            }
            continue;
        }
        if (x.starts("<!DOCTYPE")) {
            if (!root.empty()) return x.fail("DOCTYPE after the root element");
            const char* b = x.p;
            if (!x.skip_past(">")) {
                x.line = tag_line;
                return x.fail("unterminated DOCTYPE");
            }
            if (std::memchr(b, '[', (size_t)(x.p - b))) {
                x.line = tag_line;
                return x.fail("DOCTYPE with an internal subset is not supported");
            }
            continue;
        }
        if (x.starts("</")) {
            x.advance(2);
            std::string tag;
            if (!x.read_name(tag)) return x.fail("malformed end tag");
            x.skip_space();
            if (x.p >= x.end || *x.p != '>') return x.fail("malformed end tag </" + tag + ">");
            x.advance(1);
            if (open.empty()) return x.fail("end tag </" + tag + "> without a start tag");
            if (open.back() != tag) return x.fail("end tag </" + tag + "> does not match <" + open.back() + ">");
            open.pop_back();
            if (open.empty()) root_closed = true;
            continue;
        }
        x.advance(1);
        std::string tag;
        if (!x.read_name(tag)) return x.fail("malformed tag");
        std::vector<Attribute> attrs;
        bool self_closing = false;
        for (;;) {
            const char* before = x.p;
            x.skip_space();
            if (x.p >= x.end) {
                x.line = tag_line;
                return x.fail("unterminated tag <" + tag + ">");
            }
            if (*x.p == '>') {
                x.advance(1);
                break;
            }
            if (x.starts("/>")) {
                x.advance(2);
                self_closing = true;
                break;
            }
            if (*x.p == '<') {
                x.line = tag_line;
                return x.fail("unterminated tag <" + tag + ">");
            }
            if (x.p == before) return x.fail("missing space between attributes of <" + tag + ">");
            Attribute a;
            if (!x.read_name(a.name)) return x.fail("malformed attribute in <" + tag + ">");
            x.skip_space();
            if (x.p >= x.end || *x.p != '=') return x.fail("attribute '" + a.name + "' of <" + tag + "> has no value");
            x.advance(1);
            x.skip_space();
            if (x.p >= x.end || (*x.p != '"' && *x.p != '\'')) return x.fail("attribute '" + a.name + "' value is not quoted");
            const char quote = *x.p;
            x.advance(1);
            const size_t vline = x.line;
            const char* vb = x.p;
            while (x.p < x.end && *x.p != quote) {
                if (*x.p == '<') return x.fail("'<' in the value of attribute '" + a.name + "'");
                x.advance(1);
            }
            if (x.p >= x.end) {
                x.line = vline;
                return x.fail("unterminated value of attribute '" + a.name + "'");
            }
            const std::string raw(vb, (size_t)(x.p - vb));
            x.advance(1);
            if (!x.decode(raw, a.value, vline)) return false;
            for (const Attribute& b : attrs)
                if (b.name == a.name) return x.fail("attribute '" + a.name + "' repeated in <" + tag + ">");
            attrs.push_back(a);
        }
        if (open.empty()) {
            if (root_closed || !root.empty()) {
                x.line = tag_line;
                return x.fail("a second root element <" + tag + ">");
            }
            root = tag;
            if (root != "PickedPoints") {
                x.line = tag_line;
                return x.fail("root element is <" + tag + ">, not <PickedPoints> (not a MeshLab picked-points file)");
            }
        }
        if (tag == "point" && !open.empty()) {
            PickedPoint pt;
            if (!point_from(x, attrs, tag_line, pt)) return false;
            out.push_back(pt);
        }
        if (!self_closing) open.push_back(tag);
        else if (open.empty()) root_closed = true;
    }
    if (!open.empty()) return x.fail("file ends inside <" + open.back() + ">");
    if (root.empty()) {
        err = name + ": no <PickedPoints> element (not a MeshLab picked-points file)";
        return false;
    }
    return true;
}

bool parse_pp(const char* data, size_t size, const std::string& name, std::vector<PickedPoint>& out,
              std::string& err) {
    // As the other parsers: no points read before the error are left behind.
    const bool ok = parse_pp_elements(data, size, name, out, err);
    if (!ok) out.clear();
    return ok;
}

// ---------------------------------------------------------------------------------------------
bool read_landmarks3d(const std::string& path, std::vector<Landmark3d>& out, std::string& err) {
    std::string text;
    return read_whole(path, text, err) && parse_landmarks3d(text.data(), text.size(), path, out, err);
}

bool read_observations2d(const std::string& path, std::vector<Observation2d>& out, std::string& err) {
    std::string text;
    return read_whole(path, text, err) && parse_observations2d(text.data(), text.size(), path, out, err);
}

bool read_cameras(const std::string& path, std::vector<double>& cameras, std::string& err) {
    std::string text;
    return read_whole(path, text, err) && parse_cameras(text.data(), text.size(), path, cameras, err);
}

bool read_pp(const std::string& path, std::vector<PickedPoint>& out, std::string& err) {
    std::string text;
    return read_whole(path, text, err) && parse_pp(text.data(), text.size(), path, out, err);
}

bool check_landmarks3d(const std::string& name, const std::vector<Landmark3d>& l, size_t n_vertices,
                       std::string& err) {
    std::vector<size_t> first(n_vertices, 0);
    for (const Landmark3d& m : l) {
        if (m.vertex >= n_vertices) {
            err = at(name, m.line) + "vertex " + std::to_string(m.vertex) + " out of range (0.." +
                  std::to_string(n_vertices - 1) + ")";
            return false;
        }
        if (first[m.vertex]) {
            err = at(name, m.line) + "vertex " + std::to_string(m.vertex) + " given twice (first at line " +
                  std::to_string(first[m.vertex]) + ")";
            return false;
        }
        first[m.vertex] = m.line;
    }
    return true;
}

bool check_observations2d(const std::string& name, const std::vector<Observation2d>& o, size_t n_vertices,
                          size_t n_cameras, std::string& err) {
    for (const Observation2d& b : o) {
        if (b.vertex >= n_vertices) {
            err = at(name, b.line) + "vertex " + std::to_string(b.vertex) + " out of range (0.." +
                  std::to_string(n_vertices - 1) + ")";
            return false;
        }
        if (b.camera >= n_cameras) {
            err = at(name, b.line) + "camera " + std::to_string(b.camera) + " out of range (" +
                  std::to_string(n_cameras) + (n_cameras == 1 ? " camera)" : " cameras)");
            return false;
        }
    }
    // Duplicates: sort the indices by (vertex, camera, line).
    std::vector<size_t> idx(o.size());
    for (size_t i = 0; i < idx.size(); ++i) idx[i] = i;
    std::sort(idx.begin(), idx.end(), [&](size_t a, size_t b) {
        if (o[a].vertex != o[b].vertex) return o[a].vertex < o[b].vertex;
        if (o[a].camera != o[b].camera) return o[a].camera < o[b].camera;
        return o[a].line < o[b].line;
    });
    for (size_t i = 1; i < idx.size(); ++i) {
        const Observation2d& a = o[idx[i - 1]];
        const Observation2d& b = o[idx[i]];
        if (a.vertex == b.vertex && a.camera == b.camera) {
            err = at(name, b.line) + "vertex " + std::to_string(b.vertex) + " in camera " + std::to_string(b.camera) +
                  " given twice (first at line " + std::to_string(a.line) + ")";
            return false;
        }
    }
    return true;
}

}  // namespace dffd_io

// libFuzzer target: the alignment inputs of dffd/io/landmarks.h and pp.h.
//
// Every input goes through all four parsers (3D landmarks, 2D observations, cameras, MeshLab
// .pp) as it is: each refuses the others' formats within a few bytes, so this costs little and
// lets one corpus entry reach any of them. Checked: finite values, line numbers within the
// file, a camera that is not singular by the documented rule, a failure with the file name and
// nothing left behind; and, for the three record formats, agreement both ways with a reference
// written from landmarks.h (below): a file it finds valid must parse to exactly its records, one
// it finds invalid must be refused at the line it names. The range and duplicate checks then run on whatever parsed, against an
// independent verdict: they must fail exactly when some record is out of range (vertex >= 1000,
// camera >= 4) or repeats an earlier one (the same vertex; the same vertex and camera), and then
// name the line of such a record.
//
// Then the input drives generators of a valid file of each format (the documentation of
// landmarks.h and pp.h: records with '#' comments, control bytes inside comments, blank lines,
// a BOM, CRLF; cameras whose left 3x3 is far from singular; XML with a declaration, a DOCTYPE,
// comments, CDATA, other elements, attributes in any order, either quote, entities and
// character references, active given or not), which must parse to exactly the generated records.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "dffd/io/landmarks.h"
#include "dffd/io/pp.h"
#include "fuzz_check.h"
#include "fuzz_gen.h"
#include "fuzz_mesh.h"

namespace {

const std::string kName = "fuzz";
constexpr size_t kVertices = 1000, kCameras = 4;

// A message names the file.
void check_message(const std::string& err) {
    FUZZ_CHECK(err.size() > kName.size() && err.compare(0, kName.size(), kName) == 0);
}

// The line a "<name>:<line>: ..." message names, or 0.
size_t message_line(const std::string& err, const std::string& name) {
    if (err.compare(0, name.size() + 1, name + ":") != 0) return 0;
    size_t line = 0, i = name.size() + 1;
    for (; i < err.size() && err[i] >= '0' && err[i] <= '9'; ++i) line = line * 10 + static_cast<size_t>(err[i] - '0');
    return i < err.size() && err[i] == ':' ? line : 0;
}

// Line numbers are 1-based and within the file.
size_t line_count(const char* d, size_t n) {
    size_t lines = 1;
    for (size_t i = 0; i < n; ++i) lines += d[i] == '\n';
    return lines;
}

// The documented camera rule, |det M| > 1e-12 |M|_F^3, in long double. A camera the parser
// accepted must pass it up to the rounding of the parser's double arithmetic.
long double camera_ratio(const double* P) {
    const long double det =
        (long double)P[0] * ((long double)P[5] * P[10] - (long double)P[6] * P[9]) -
        (long double)P[1] * ((long double)P[4] * P[10] - (long double)P[6] * P[8]) +
        (long double)P[2] * ((long double)P[4] * P[9] - (long double)P[5] * P[8]);
    long double f2 = 0;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) f2 += (long double)P[4 * i + j] * P[4 * i + j];
    return std::fabs(det) / (f2 * std::sqrt(f2));
}

// check_landmarks3d against the independent verdict: the lines of the records that are out of
// range or repeat an earlier vertex.
void check_landmark_checks(const std::vector<dffd_io::Landmark3d>& l) {
    std::set<size_t> bad;
    std::set<uint32_t> seen;
    for (const dffd_io::Landmark3d& x : l) {
        if (x.vertex >= kVertices || !seen.insert(x.vertex).second) bad.insert(x.line);
    }
    std::string why;
    const bool ok = dffd_io::check_landmarks3d(kName, l, kVertices, why);
    FUZZ_CHECK(ok == bad.empty());
    if (!ok) FUZZ_CHECK(bad.count(message_line(why, kName)) == 1);
}

// check_observations2d likewise: out of range, or the same (vertex, camera) as an earlier record.
void check_observation_checks(const std::vector<dffd_io::Observation2d>& o) {
    std::set<size_t> range, dup;
    std::set<std::pair<uint32_t, uint32_t>> seen;
    for (const dffd_io::Observation2d& x : o) {
        if (x.vertex >= kVertices || x.camera >= kCameras) range.insert(x.line);
        if (!seen.insert({x.vertex, x.camera}).second) dup.insert(x.line);
    }
    std::string why;
    const bool ok = dffd_io::check_observations2d(kName, o, kVertices, kCameras, why);
    FUZZ_CHECK(ok == (range.empty() && dup.empty()));
    if (!ok) FUZZ_CHECK((range.empty() ? dup : range).count(message_line(why, kName)) == 1);
}

// ---------------------------------------------------------------------------------------------
// The reference for the three record formats, from landmarks.h alone: a UTF-8 BOM skipped; lines
// end at LF; '#' starts a comment; a control byte (below 0x20 but tab, VT, FF, CR; or DEL)
// before it is an error; tokens are separated by space, tab, CR, VT, FF; blank lines skipped.
// Indices are decimal digits (at most 2^32 - 1); numbers are decimals ([+-] digits [. digits]
// or . digits, then [eE] [+-] digits) whose value (strtod) is finite, an underflow reading as
// a signed zero. Cameras: 12 numbers, and the documented |det M| > 1e-12 |M|_F^3, decided in
// long double with a margin (unsure within a factor of 2 of the bound); at least one camera.

enum class Ref { Valid, Invalid, Unsure };

struct Record {
    size_t line;
    std::vector<std::string> tokens;
};

struct Records {
    std::vector<Record> records;
    size_t bad_line = 0;  // a control byte's line, or 0
};

Records records_of(const char* d, size_t n) {
    Records r;
    size_t i = n >= 3 && static_cast<unsigned char>(d[0]) == 0xEF && static_cast<unsigned char>(d[1]) == 0xBB &&
                       static_cast<unsigned char>(d[2]) == 0xBF
                   ? 3
                   : 0;
    for (size_t line = 1; i < n; ++line) {
        size_t e = i;
        while (e < n && d[e] != '\n') ++e;
        size_t c = i;
        while (c < e && d[c] != '#') ++c;
        Record rec{line, {}};
        std::string tok;
        for (size_t k = i; k < c; ++k) {
            const unsigned char ch = static_cast<unsigned char>(d[k]);
            if ((ch < 0x20 && ch != '\t' && ch != '\v' && ch != '\f' && ch != '\r') || ch == 0x7f) {
                r.bad_line = line;
                return r;
            }
            if (ch == ' ' || ch == '\t' || ch == '\v' || ch == '\f' || ch == '\r') {
                if (!tok.empty()) rec.tokens.push_back(tok);
                tok.clear();
            } else {
                tok += static_cast<char>(ch);
            }
        }
        if (!tok.empty()) rec.tokens.push_back(tok);
        if (!rec.tokens.empty()) r.records.push_back(rec);
        i = e + 1;
    }
    return r;
}

bool ref_index(const std::string& t, uint32_t& v) {
    if (t.empty()) return false;
    uint64_t x = 0;
    for (char ch : t) {
        if (ch < '0' || ch > '9') return false;
        x = x > 0xFFFFFFFFull ? x : x * 10 + static_cast<uint64_t>(ch - '0');
    }
    if (x > 0xFFFFFFFFull) return false;
    v = static_cast<uint32_t>(x);
    return true;
}

bool ref_number(const std::string& t, double& v) {
    size_t i = 0;
    if (i < t.size() && (t[i] == '+' || t[i] == '-')) ++i;
    size_t digits = 0;
    while (i < t.size() && t[i] >= '0' && t[i] <= '9') ++i, ++digits;
    if (i < t.size() && t[i] == '.') {
        ++i;
        while (i < t.size() && t[i] >= '0' && t[i] <= '9') ++i, ++digits;
    }
    if (digits == 0) return false;
    if (i < t.size() && (t[i] == 'e' || t[i] == 'E')) {
        ++i;
        if (i < t.size() && (t[i] == '+' || t[i] == '-')) ++i;
        const size_t start = i;
        while (i < t.size() && t[i] >= '0' && t[i] <= '9') ++i;
        if (i == start) return false;
    }
    if (i != t.size()) return false;
    v = std::strtod(t.c_str(), nullptr);
    return std::isfinite(v);
}

// The line a failure must name for a Ref::Invalid (0: a whole-file message).
Ref ref_landmarks(const Records& r, std::vector<dffd_io::Landmark3d>& out, size_t& line) {
    line = r.bad_line;
    for (const Record& rec : r.records) {
        if (r.bad_line && rec.line > r.bad_line) break;
        dffd_io::Landmark3d m;
        m.line = rec.line;
        if (rec.tokens.size() != 4 || !ref_index(rec.tokens[0], m.vertex) || !ref_number(rec.tokens[1], m.xyz[0]) ||
            !ref_number(rec.tokens[2], m.xyz[1]) || !ref_number(rec.tokens[3], m.xyz[2])) {
            line = rec.line;
            return Ref::Invalid;
        }
        out.push_back(m);
    }
    return r.bad_line ? Ref::Invalid : Ref::Valid;
}

Ref ref_observations(const Records& r, std::vector<dffd_io::Observation2d>& out, size_t& line) {
    line = r.bad_line;
    for (const Record& rec : r.records) {
        if (r.bad_line && rec.line > r.bad_line) break;
        dffd_io::Observation2d o;
        o.line = rec.line;
        if (rec.tokens.size() != 4 || !ref_index(rec.tokens[0], o.vertex) || !ref_index(rec.tokens[1], o.camera) ||
            !ref_number(rec.tokens[2], o.u) || !ref_number(rec.tokens[3], o.v)) {
            line = rec.line;
            return Ref::Invalid;
        }
        out.push_back(o);
    }
    return r.bad_line ? Ref::Invalid : Ref::Valid;
}

Ref ref_cameras(const Records& r, std::vector<double>& out, size_t& line) {
    line = r.bad_line;
    bool unsure = false;
    for (const Record& rec : r.records) {
        if (r.bad_line && rec.line > r.bad_line) break;
        double P[12];
        bool ok = rec.tokens.size() == 12;
        for (size_t k = 0; ok && k < 12; ++k) ok = ref_number(rec.tokens[k], P[k]);
        if (!ok) {
            line = rec.line;
            return unsure ? Ref::Unsure : Ref::Invalid;
        }
        const long double q = camera_ratio(P);
        if (q <= 0.5e-12L) {
            line = rec.line;
            return unsure ? Ref::Unsure : Ref::Invalid;
        }
        unsure = unsure || q <= 2e-12L;
        out.insert(out.end(), P, P + 12);
    }
    if (r.bad_line) return unsure ? Ref::Unsure : Ref::Invalid;
    if (out.empty()) return Ref::Invalid;  // "no cameras", line 0
    return unsure ? Ref::Unsure : Ref::Valid;
}

// A parse against its reference: valid, the same values; invalid, a refusal at the line.
template <class T, class Same>
void check_against(Ref ref, bool ok, const std::vector<T>& got, const std::vector<T>& want, size_t line,
                   const std::string& err, const char* what, Same same) {
    if (ref == Ref::Unsure) return;
    if (ref == Ref::Valid && !ok) {
        std::fprintf(stderr, "fuzz: the %s parser refused a valid file: %s\n", what, err.c_str());
        FUZZ_FAIL("false failure: valid records refused");
    }
    if (ref == Ref::Invalid) {
        if (ok) std::fprintf(stderr, "fuzz: the %s parser accepted an invalid file (line %zu)\n", what, line);
        FUZZ_CHECK(!ok);
        if (line) FUZZ_CHECK(message_line(err, kName) == line);
        else FUZZ_CHECK(message_line(err, kName) == 0);
        return;
    }
    FUZZ_CHECK(got.size() == want.size());
    for (size_t i = 0; i < got.size(); ++i) FUZZ_CHECK(same(got[i], want[i]));
}

bool same_landmark(const dffd_io::Landmark3d& a, const dffd_io::Landmark3d& b) {
    return a.vertex == b.vertex && a.line == b.line && std::memcmp(a.xyz, b.xyz, sizeof a.xyz) == 0;
}
bool same_observation(const dffd_io::Observation2d& a, const dffd_io::Observation2d& b) {
    return a.vertex == b.vertex && a.camera == b.camera && a.line == b.line && std::memcmp(&a.u, &b.u, 8) == 0 &&
           std::memcmp(&a.v, &b.v, 8) == 0;
}
bool same_double(const double& a, const double& b) { return std::memcmp(&a, &b, 8) == 0; }

void check_raw(const char* d, size_t size) {
    const size_t lines = line_count(d, size);
    std::string err;
    const Records recs = records_of(d, size);
    size_t ref_line = 0;

    std::vector<dffd_io::Landmark3d> l, l_ref;
    const Ref rl = ref_landmarks(recs, l_ref, ref_line);
    const bool ok_l = dffd_io::parse_landmarks3d(d, size, kName, l, err);
    check_against(rl, ok_l, l, l_ref, ref_line, err, "landmark", same_landmark);
    if (ok_l) {
        for (const dffd_io::Landmark3d& x : l) {
            FUZZ_CHECK(x.line >= 1 && x.line <= lines);
            for (double v : x.xyz) FUZZ_CHECK(std::isfinite(v));
        }
        check_landmark_checks(l);
    } else {
        check_message(err);
        FUZZ_CHECK(l.empty());
    }

    std::vector<dffd_io::Observation2d> o, o_ref;
    err.clear();
    const Ref ro = ref_observations(recs, o_ref, ref_line);
    const bool ok_o = dffd_io::parse_observations2d(d, size, kName, o, err);
    check_against(ro, ok_o, o, o_ref, ref_line, err, "observation", same_observation);
    if (ok_o) {
        for (const dffd_io::Observation2d& x : o) {
            FUZZ_CHECK(x.line >= 1 && x.line <= lines);
            FUZZ_CHECK(std::isfinite(x.u) && std::isfinite(x.v));
        }
        check_observation_checks(o);
    } else {
        check_message(err);
        FUZZ_CHECK(o.empty());
    }

    std::vector<double> cams, cams_ref;
    err.clear();
    const Ref rc = ref_cameras(recs, cams_ref, ref_line);
    const bool ok_c = dffd_io::parse_cameras(d, size, kName, cams, err);
    check_against(rc, ok_c, cams, cams_ref, ref_line, err, "camera", same_double);
    if (ok_c) {
        FUZZ_CHECK(!cams.empty() && cams.size() % 12 == 0);
        for (double v : cams) FUZZ_CHECK(std::isfinite(v));
        for (size_t c = 0; c < cams.size(); c += 12) FUZZ_CHECK(camera_ratio(cams.data() + c) > 0.999e-12L);
    } else {
        check_message(err);
        FUZZ_CHECK(cams.empty());
    }

    std::vector<dffd_io::PickedPoint> pp;
    err.clear();
    if (dffd_io::parse_pp(d, size, kName, pp, err)) {
        for (const dffd_io::PickedPoint& x : pp) {
            FUZZ_CHECK(x.line >= 1 && x.line <= lines);
            for (double v : x.xyz) FUZZ_CHECK(std::isfinite(v));
        }
    } else {
        check_message(err);
        FUZZ_CHECK(pp.empty());
    }
}

// ---------------------------------------------------------------------------------------------
// Generators of valid files.

// A comment for a record format: after '#' anything but a line end, control bytes included.
std::string record_comment(fuzz::Choices& c) {
    if (c.one_in(4)) return std::string("# \x01\x02 bell \x07 esc \x1b") + (c.one_in(2) ? " \xff\xfe" : "");
    return "#" + fuzz::comment_text(c);
}

struct RecordFile {
    fuzz::TextWriter w;
    fuzz::Choices& c;
    RecordFile(fuzz::Choices& ch) : w(fuzz::text_style(ch, true)), c(ch) {}
    void filler() {
        while (c.one_in(5)) w.line(fuzz::lead(c) + (c.one_in(2) ? record_comment(c) : std::string()));
    }
    // A record of tokens; returns its line.
    size_t record(const std::vector<std::string>& tokens) {
        filler();
        std::string line = fuzz::lead(c);
        for (size_t i = 0; i < tokens.size(); ++i) line += (i ? fuzz::sep(c) : "") + tokens[i];
        if (c.one_in(6)) line += fuzz::sep(c) + record_comment(c);
        w.line(line);
        return w.lines();
    }
    std::string finish() {
        filler();
        return w.finish();
    }
};

std::string index_token(fuzz::Choices& c, uint32_t max) { return std::to_string(c.below(max)); }

void check_generated_landmarks(fuzz::Choices& c) {
    RecordFile f(c);
    std::vector<dffd_io::Landmark3d> want;
    for (uint32_t n = c.below(12); n-- > 0;) {
        dffd_io::Landmark3d m;
        const std::string k = index_token(c, 2000);
        m.vertex = static_cast<uint32_t>(std::stoul(k));
        std::vector<std::string> t{k};
        for (double& x : m.xyz) {
            const fuzz::Real r = fuzz::real(c);
            t.push_back(r.tok);
            x = r.value;
        }
        m.line = f.record(t);
        want.push_back(m);
    }
    const std::string file = f.finish();
    const fuzz::Exact bytes(file);
    std::vector<dffd_io::Landmark3d> got;
    std::string err;
    if (!dffd_io::parse_landmarks3d(bytes.data(), bytes.size(), "generated", got, err)) {
        fuzz::show_false_failure(file, err);
        FUZZ_FAIL("false failure: valid 3D landmarks refused");
    }
    FUZZ_CHECK(got.size() == want.size());
    for (size_t i = 0; i < got.size(); ++i) {
        FUZZ_CHECK(got[i].vertex == want[i].vertex && got[i].line == want[i].line);
        FUZZ_CHECK(std::memcmp(got[i].xyz, want[i].xyz, sizeof want[i].xyz) == 0);
    }
    check_landmark_checks(got);
}

void check_generated_observations(fuzz::Choices& c) {
    RecordFile f(c);
    std::vector<dffd_io::Observation2d> want;
    for (uint32_t n = c.below(12); n-- > 0;) {
        dffd_io::Observation2d o;
        const std::string k = index_token(c, 1200), cam = index_token(c, 5);
        o.vertex = static_cast<uint32_t>(std::stoul(k));
        o.camera = static_cast<uint32_t>(std::stoul(cam));
        const fuzz::Real u = fuzz::real(c), v = fuzz::real(c);
        o.u = u.value;
        o.v = v.value;
        o.line = f.record({k, cam, u.tok, v.tok});
        want.push_back(o);
    }
    const std::string file = f.finish();
    const fuzz::Exact bytes(file);
    std::vector<dffd_io::Observation2d> got;
    std::string err;
    if (!dffd_io::parse_observations2d(bytes.data(), bytes.size(), "generated", got, err)) {
        fuzz::show_false_failure(file, err);
        FUZZ_FAIL("false failure: valid 2D observations refused");
    }
    FUZZ_CHECK(got.size() == want.size());
    for (size_t i = 0; i < got.size(); ++i) {
        FUZZ_CHECK(got[i].vertex == want[i].vertex && got[i].camera == want[i].camera && got[i].line == want[i].line);
        FUZZ_CHECK(std::memcmp(&got[i].u, &want[i].u, 8) == 0 && std::memcmp(&got[i].v, &want[i].v, 8) == 0);
    }
    check_observation_checks(got);
}

// Cameras: a left 3x3 with a dominant diagonal (|det| / |M|_F^3 above 1e-2, far from the
// documented 1e-12) scaled by a power of ten (10^-150 .. 10^150), and any finite fourth column.
void check_generated_cameras(fuzz::Choices& c) {
    RecordFile f(c);
    std::vector<double> want;
    for (uint32_t n = 1 + c.below(6); n-- > 0;) {
        // Mostly moderate scales; sometimes beyond 1e102, where |M|_F^3 overflows a double (and
        // below 1e-103, where it underflows).
        const double scale = std::pow(10.0, static_cast<double>(c.one_in(8) ? c.range(-150, 150) : c.range(-30, 30)));
        std::vector<std::string> t;
        double exact[12], P[12];
        for (int i = 0; i < 12; ++i) {
            const int row = i / 4, col = i % 4;
            double v;
            if (col == 3) {
                v = fuzz::any_double(c);
                if (c.below(3) != 0) v = static_cast<double>(c.range(-100000, 100000)) / 16.0;
            } else {
                v = static_cast<double>(c.range(-8, 8)) * scale;
                if (row == col) v = static_cast<double>((c.one_in(2) ? 1 : -1) * c.range(50, 60)) * scale;
            }
            exact[i] = v;
            t.push_back(fuzz::number_token(c, v, false));
            P[i] = fuzz::strtod_value(t.back());
        }
        // A short form ("%.2f" of 1e-20 is "0.00") may have made it singular: then every entry
        // in full.
        if (!(camera_ratio(P) > 1e-6L))
            for (int i = 0; i < 12; ++i) {
                t[static_cast<size_t>(i)] = fuzz::fmt("%.17g", exact[i]);
                P[i] = fuzz::strtod_value(t[static_cast<size_t>(i)]);
            }
        want.insert(want.end(), P, P + 12);
        f.record(t);
    }
    const std::string file = f.finish();
    const fuzz::Exact bytes(file);
    std::vector<double> got;
    std::string err;
    if (!dffd_io::parse_cameras(bytes.data(), bytes.size(), "generated", got, err)) {
        fuzz::show_false_failure(file, err);
        FUZZ_FAIL("false failure: valid cameras refused");
    }
    FUZZ_CHECK(fuzz::same_bits(got, want));
}

// Picked points: XML text, counting lines as it goes.
struct Xml {
    std::string s;
    size_t line = 1;
    void put(const std::string& t) {
        for (char ch : t) line += ch == '\n';
        s += t;
    }
};

void utf8(uint32_t cp, std::string& out) {
    if (cp < 0x80) {
        out += static_cast<char>(cp);
    } else if (cp < 0x800) {
        out += static_cast<char>(0xC0 | (cp >> 6));
        out += static_cast<char>(0x80 | (cp & 0x3F));
    } else if (cp < 0x10000) {
        out += static_cast<char>(0xE0 | (cp >> 12));
        out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
        out += static_cast<char>(0x80 | (cp & 0x3F));
    } else {
        out += static_cast<char>(0xF0 | (cp >> 18));
        out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
        out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
        out += static_cast<char>(0x80 | (cp & 0x3F));
    }
}

std::string xml_space(fuzz::Choices& c) {
    static const char* const spaces[] = {" ", " ", "\n", "\t", "\r\n  ", "  \n\t"};
    return spaces[c.below(6)];
}

// An attribute value: the XML for the text (UTF-8; code points given), each character raw or as
// a character reference (decimal or hex, &#x with digits of either case) or, for the five predefined ones, as its entity.
std::string encode(fuzz::Choices& c, const std::vector<uint32_t>& cps, char quote) {
    std::string out;
    for (uint32_t cp : cps) {
        const bool must = cp == '<' || cp == '&' || cp == static_cast<uint32_t>(quote);
        const uint32_t how = must ? 1 + c.below(3) : (c.one_in(12) ? 1 + c.below(3) : 0);
        if (how == 1) {
            out += "&#" + std::to_string(cp) + ";";
        } else if (how == 2) {
            char hex[24];
            std::snprintf(hex, sizeof hex, c.one_in(2) ? "&#x%x;" : "&#x%X;", cp);
            out += hex;
        } else if (how == 3 && (cp == '<' || cp == '>' || cp == '&' || cp == '"' || cp == '\'')) {
            out += cp == '<' ? "&lt;" : cp == '>' ? "&gt;" : cp == '&' ? "&amp;" : cp == '"' ? "&quot;" : "&apos;";
        } else if (how == 3) {
            out += "&#" + std::to_string(cp) + ";";
        } else {
            utf8(cp, out);
        }
    }
    return out;
}

std::vector<uint32_t> code_points(const std::string& ascii) { return std::vector<uint32_t>(ascii.begin(), ascii.end()); }

void check_generated_pp(fuzz::Choices& c) {
    Xml x;
    std::vector<dffd_io::PickedPoint> want;
    if (c.one_in(4)) x.put("\xef\xbb\xbf");
    if (c.below(3) != 0) x.put("<?xml version=\"1.0\" encoding=\"UTF-8\"?>" + xml_space(c));
    if (c.one_in(2)) x.put("<!DOCTYPE PickedPoints>" + xml_space(c));
    if (c.one_in(4)) x.put("<!-- made by fuzz_landmarks -->" + xml_space(c));
    x.put("<PickedPoints>");
    for (uint32_t n = c.below(10); n-- > 0;) {
        x.put(xml_space(c));
        switch (c.below(8)) {
            case 0:
                x.put("<DocumentData>" + xml_space(c) + "<DataFileName name=\"head.ply\"/>" + xml_space(c) +
                      "<templateName name=\"\"/>" + xml_space(c) + "<DateTime time=\"10:00:00\" date=\"2024-01-01\"/>" +
                      xml_space(c) + "<User name='me'/>" + xml_space(c) + "</DocumentData>");
                continue;
            case 1: x.put("<!-- <point x=\"1\" y=\"2\" z=\"3\" name=\"no\"/> -->"); continue;
            case 2: x.put("<![CDATA[ <point x='1'/> & ]]>"); continue;
            case 3: x.put("<info version=\"2\">some text &amp; more</info>"); continue;
            default: break;
        }
        dffd_io::PickedPoint p;
        p.line = x.line;
        p.active = true;
        struct Attr {
            std::string name;
            std::vector<uint32_t> value;
        };
        std::vector<Attr> attrs;
        static const char* const axes[] = {"x", "y", "z"};
        for (int k = 0; k < 3; ++k) {
            const fuzz::Real r = fuzz::real(c);
            p.xyz[k] = r.value;
            attrs.push_back({axes[k], code_points(r.tok)});
        }
        static const uint32_t kChars[] = {'a', 'B', '_', ' ', '<', '>', '&', '"', '\'', 0xE9, 0x4E2D, 0x1F642, '1', '#'};
        std::vector<uint32_t> name;
        for (uint32_t k = c.below(8); k-- > 0;) name.push_back(kChars[c.below(14)]);
        p.name.clear();
        for (uint32_t cp : name) utf8(cp, p.name);
        attrs.push_back({"name", name});
        const uint32_t active = c.below(5);  // 0: not given (1), then 1, 0, true, false
        if (active) {
            static const char* const values[] = {"1", "0", "true", "false"};
            attrs.push_back({"active", code_points(values[active - 1])});
            p.active = active == 1 || active == 3;
        }
        for (size_t i = attrs.size(); i > 1; --i) std::swap(attrs[i - 1], attrs[c.below(static_cast<uint32_t>(i))]);
        std::string tag = "<point";
        for (const Attr& a : attrs) {
            const char q = c.one_in(3) ? '\'' : '"';
            tag += xml_space(c) + a.name + (c.one_in(6) ? xml_space(c) : "") + "=" + (c.one_in(6) ? xml_space(c) : "") +
                   q + encode(c, a.value, q) + q;
        }
        switch (c.below(4)) {
            case 1: tag += xml_space(c) + "/>"; break;
            case 2: tag += "></point>"; break;
            case 3: tag += ">" + xml_space(c) + "</point" + (c.one_in(2) ? xml_space(c) : "") + ">"; break;
            default: tag += "/>"; break;
        }
        x.put(tag);
        want.push_back(p);
    }
    x.put(xml_space(c) + "</PickedPoints>");
    if (c.one_in(3)) x.put(xml_space(c) + "<!-- end -->" + xml_space(c));
    const fuzz::Exact bytes(x.s);
    std::vector<dffd_io::PickedPoint> got;
    std::string err;
    if (!dffd_io::parse_pp(bytes.data(), bytes.size(), "generated", got, err)) {
        fuzz::show_false_failure(x.s, err);
        FUZZ_FAIL("false failure: a valid .pp file refused");
    }
    FUZZ_CHECK(got.size() == want.size());
    for (size_t i = 0; i < got.size(); ++i) {
        FUZZ_CHECK(got[i].name == want[i].name && got[i].active == want[i].active && got[i].line == want[i].line);
        FUZZ_CHECK(std::memcmp(got[i].xyz, want[i].xyz, sizeof want[i].xyz) == 0);
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    check_raw(reinterpret_cast<const char*>(data), size);
    fuzz::Choices c(data, size);
    check_generated_landmarks(c);
    check_generated_observations(c);
    check_generated_cameras(c);
    check_generated_pp(c);
    return 0;
}

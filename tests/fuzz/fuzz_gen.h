// Generators of valid files for the reader targets (issue 14: an oracle that fails on a false
// failure). Every reader target runs each input twice: the bytes as they are (checked against
// the invariants of a parse, success or failure), and the bytes as the choices of a generator
// that writes a file valid by the format's documentation, with the values it holds. The reader
// must accept that file and give back exactly those values: a refusal is a false failure, a
// different value a wrong answer. The generators share no code with src/io: numbers are
// formatted with snprintf and their values taken from strtod (glibc, correctly rounded, in the
// C locale the targets run in), not from std::to_chars / std::from_chars.
//
// The choices: the input's bytes one after the other; past the end every choice is 0 (the
// first alternative), so every input, the empty one too, gives a valid file.
#ifndef DFFD_TESTS_FUZZ_GEN_H
#define DFFD_TESTS_FUZZ_GEN_H

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "fuzz_check.h"

namespace fuzz {

class Choices {
public:
    Choices(const uint8_t* data, size_t size) : p_(data), end_(data + size) {}
    uint8_t byte() { return p_ < end_ ? *p_++ : 0; }
    // 0 .. n-1 (n >= 1); one byte for n <= 256, two for n <= 65536, else four.
    uint32_t below(uint32_t n) {
        if (n <= 1) return 0;
        uint32_t v = byte();
        if (n > 256) v |= static_cast<uint32_t>(byte()) << 8;
        if (n > 65536) v |= static_cast<uint32_t>(byte()) << 16 | static_cast<uint32_t>(byte()) << 24;
        return v % n;
    }
    // lo .. hi
    long long range(long long lo, long long hi) {
        const uint64_t span = static_cast<uint64_t>(hi - lo);
        uint64_t v = 0;
        if (span < 256) return lo + static_cast<long long>(below(static_cast<uint32_t>(span + 1)));
        for (int i = 0; i < 8; ++i) v = v << 8 | byte();
        return lo + static_cast<long long>(span == UINT64_MAX ? v : v % (span + 1));
    }
    // true one time in n (the first choice, 0, is false: an exhausted input takes the plain way).
    bool one_in(uint32_t n) { return below(n) == n - 1; }
    uint64_t u64() {
        uint64_t v = 0;
        for (int i = 0; i < 8; ++i) v = v << 8 | byte();
        return v;
    }
    bool done() const { return p_ >= end_; }

private:
    const uint8_t* p_;
    const uint8_t* end_;
};

// The bytes of s in a heap block of exactly their size (ASan then sees a read past the end;
// a std::string has a NUL and spare capacity behind it).
class Exact {
public:
    explicit Exact(const std::string& s) : p_(new char[s.empty() ? 1 : s.size()]), n_(s.size()) {
        if (n_) std::memcpy(p_.get(), s.data(), n_);
    }
    const char* data() const { return p_.get(); }
    size_t size() const { return n_; }

private:
    std::unique_ptr<char[]> p_;
    size_t n_;
};

// strtod's value of a token (the whole token must be consumed).
inline double strtod_value(const std::string& t) {
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    FUZZ_CHECK(end == t.c_str() + t.size());
    return v;
}

// A decimal number token and its value. `floats`: the value is a float (for PLY float
// properties). The forms are those dffd/io/mesh.h documents: an optional sign ('+' too),
// digits with or without a point, digits on either side of it or on one only, an exponent with
// 'e' or 'E' and an optional sign, leading zeros, hundreds of digits, and decimals that
// underflow (read as a signed zero). Never nan, inf or a value that overflows.
struct Real {
    std::string tok;
    double value = 0;
};

inline std::string fmt(const char* f, double v, int prec = -1) {
    char buf[512];
    const int n = prec < 0 ? std::snprintf(buf, sizeof buf, f, v) : std::snprintf(buf, sizeof buf, f, prec, v);
    FUZZ_CHECK(n > 0 && static_cast<size_t>(n) < sizeof buf);
    return std::string(buf, static_cast<size_t>(n));
}

inline double any_double(Choices& c) {
    uint64_t u = c.u64();
    double v;
    std::memcpy(&v, &u, 8);
    if (!std::isfinite(v)) v = static_cast<double>(u >> 40) / 1024.0;
    return v;
}

// A token for v in one of the forms real() documents (the value read back may differ from v by
// the rounding of the form: take it from strtod_value).
inline std::string number_token(Choices& c, double v, bool floats) {
    std::string tok;
    if (floats) v = static_cast<double>(static_cast<float>(v));
    if (!std::isfinite(v)) v = 0.5;
    switch (c.below(8)) {
        case 0: tok = fmt("%.17g", v); break;
        case 1: tok = fmt(floats ? "%.9g" : "%.17g", v); break;
        case 2: tok = fmt("%.*e", v, static_cast<int>(c.below(20))); break;
        case 3: tok = fmt("%.*E", v, static_cast<int>(c.below(20))); break;
        case 4: tok = std::fabs(v) < 1e30 ? fmt("%.*f", v, static_cast<int>(c.below(30))) : fmt("%.17g", v); break;
        case 5: tok = fmt("%.*g", v, static_cast<int>(1 + c.below(20))); break;
        case 6: tok = fmt("%.17e", v); break;
        default: tok = fmt("%.3g", v); break;
    }
    // A short form of a value next to the largest double may round beyond it ("%.1e" of
    // -1.79e308 is "-1.8e+308", which reads as -inf): then the value in full, which reads back
    // exactly (found by fuzz_landmarks: a camera file the generator meant as valid).
    if (!std::isfinite(std::strtod(tok.c_str(), nullptr))) tok = fmt("%.17g", v);
    // Variants of the same number: a '+', leading zeros, no digit before or after the point.
    const bool neg = tok[0] == '-';
    std::string body = neg ? tok.substr(1) : tok;
    switch (c.below(6)) {
        case 1:
            if (body.size() > 1 && body[0] == '0' && body[1] == '.') body = body.substr(1);  // ".5"
            break;
        case 2:
            if (body.find_first_of(".eE") == std::string::npos) body += '.';  // "5."
            break;
        case 3: body = std::string(1 + c.below(5), '0') + body; break;  // "0005"
        case 4: {
            const size_t e = body.find_first_of("eE");
            if (e != std::string::npos && e + 1 < body.size() && body[e + 1] != '-' && body[e + 1] != '+')
                body.insert(e + 1, "+");
            break;
        }
        default: break;
    }
    tok = (neg ? "-" : (c.one_in(4) ? "+" : "")) + body;
    return tok;
}

inline Real real(Choices& c, bool floats = false) {
    Real r;
    double v = 0;
    switch (c.below(10)) {
        case 0:
        case 1: v = static_cast<double>(c.range(-1000, 1000)); break;
        case 2: v = static_cast<double>(c.range(-100000, 100000)) / 64.0; break;
        case 3: v = any_double(c); break;
        case 4: v = std::ldexp(static_cast<double>(c.range(-(1 << 20), 1 << 20)), static_cast<int>(c.range(-1074, 1000))); break;
        case 5: v = static_cast<double>(c.range(-9999, 9999)) * std::pow(10.0, static_cast<double>(c.range(-30, 30))); break;
        case 6: {  // long digit strings: many leading zeros after the point, or a long integer part
            const int zeros = static_cast<int>(c.below(400));
            const long long digits = c.range(1, 999999);
            if (c.one_in(2)) {
                r.tok = (c.one_in(2) ? "-0." : "0.") + std::string(static_cast<size_t>(zeros), '0') + std::to_string(digits);
            } else {
                r.tok = std::to_string(digits) + std::string(static_cast<size_t>(zeros % 300), '0') +
                        (c.one_in(2) ? ".5" : "");
                if (c.one_in(2)) r.tok += "e-" + std::to_string(zeros % 300);
            }
            break;
        }
        case 7: {  // underflow to a signed zero, or signed zeros written in other ways
            static const char* const forms[] = {"1e-400", "-1e-400", "-0", "-0.0", "0e999", "-0e-5", "2.4703282292062327e-324",
                                                "0.0000", "+0", "00000"};
            r.tok = forms[c.below(10)];
            break;
        }
        case 8: {  // the extremes that still read as finite numbers
            static const char* const forms[] = {"1.7976931348623157e308", "-1.7976931348623157e+308",
                                                "2.2250738585072014e-308", "4.9406564584124654e-324",
                                                "2.4703282292062328e-324", "1e308", "179769313486231570000e288",
                                                "3.4028234663852886e38", "1.4e-45", "-3.4028234e38"};
            r.tok = forms[c.below(10)];
            break;
        }
        default: v = static_cast<double>(c.range(-30, 30)) / 8.0; break;
    }
    if (r.tok.empty()) r.tok = number_token(c, v, floats);
    r.value = strtod_value(r.tok);
    if (floats) r.value = static_cast<double>(static_cast<float>(r.value));
    if (!std::isfinite(r.value)) {
        r.tok = "0";
        r.value = 0;
    }
    return r;
}

// An integer token for v: as it is, with a '+' or with leading zeros.
inline std::string int_token(Choices& c, long long v) {
    std::string s = std::to_string(v < 0 ? -static_cast<unsigned long long>(v) : static_cast<unsigned long long>(v));
    switch (c.below(5)) {
        case 3: s = std::string(1 + c.below(3), '0') + s; break;
        default: break;
    }
    if (v < 0) return "-" + s;
    return (c.below(5) == 4 ? "+" : "") + s;
}

// ---------------------------------------------------------------------------------------------
// The text around the records, as every text format of dffd_io documents it: an optional UTF-8
// BOM, LF or CRLF line ends, the last line with or without its end, white space (spaces and
// tabs) between and around tokens, and, where the format has them, '#' comment lines, comments
// after a record and blank lines.

struct TextStyle {
    bool bom = false, crlf = false, last_newline = true, comments = true;
};

inline TextStyle text_style(Choices& c, bool comments) {
    TextStyle s;
    const uint32_t b = c.byte();
    s.bom = b & 1;
    s.crlf = b & 2;
    s.last_newline = !(b & 4);
    s.comments = comments;
    return s;
}

inline std::string sep(Choices& c) {
    static const char* const seps[] = {" ", " ", "\t", "  ", " \t ", "   "};
    return seps[c.below(6)];
}

inline std::string lead(Choices& c) {
    static const char* const leads[] = {"", "", "", " ", "\t", "  "};
    return leads[c.below(6)];
}

// A comment's text (after the '#'): ASCII, UTF-8, numbers and keywords that must not be read.
inline std::string comment_text(Choices& c) {
    static const char* const texts[] = {"", " comment", " v 1 2 3", " f 1 2 3", " 1 2 3 4", " \xc3\xa9t\xc3\xa9 \xe4\xb8\xad",
                                        "#", " OFF 3 1 0", " ply", " \xf0\x9f\x99\x82 tab\there"};
    return texts[c.below(10)];
}

// Lines are joined with the style's line end.
class TextWriter {
public:
    explicit TextWriter(const TextStyle& s) : s_(s) {
        if (s.bom) out_ = "\xef\xbb\xbf";
    }
    void line(const std::string& l) {
        out_ += l;
        out_ += s_.crlf ? "\r\n" : "\n";
        ++lines_;
    }
    // Between records: blank lines and comment lines, sometimes.
    void filler(Choices& c) {
        if (!s_.comments) return;
        while (c.one_in(5)) {
            if (c.one_in(2))
                line(lead(c) + "#" + comment_text(c));
            else
                line(lead(c));
        }
    }
    // A comment after a record, sometimes.
    std::string tail(Choices& c) {
        if (!s_.comments || !c.one_in(6)) return "";
        return sep(c) + "#" + comment_text(c);
    }
    std::string finish() {
        if (!s_.last_newline && lines_ > 0) out_.resize(out_.size() - (s_.crlf ? 2 : 1));
        return out_;
    }
    size_t lines() const { return lines_; }

private:
    TextStyle s_;
    std::string out_;
    size_t lines_ = 0;
};

// The bit patterns of two arrays of doubles are the same (a -0 is not a 0).
inline bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
    return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), 8 * a.size()) == 0);
}

// Shown on a false failure before the abort: the generated file and the reader's message.
inline void show_false_failure(const std::string& file, const std::string& err) {
    std::fprintf(stderr, "fuzz: the reader refused a valid file: %s\n--- the file (%zu bytes) ---\n", err.c_str(),
                 file.size());
    std::fwrite(file.data(), 1, file.size() < 4096 ? file.size() : 4096, stderr);
    std::fprintf(stderr, "\n---\n");
}

}  // namespace fuzz

#endif

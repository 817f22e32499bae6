// dffd_io's one text scanner, shared by every reader (mesh formats, landmarks, cameras, picked
// points, displacements, PNM headers): the message form, the text check, line splitting with
// line counting, a stream cursor, tokens and strict numbers. Internal to src/io.
//
// - Messages: "<name>:<line>: <what>" at a line of text, "<name>: byte <offset>: <what>" in binary
//   data, "<name>: <what>" for the file as a whole (message(), Report).
// - Text: a UTF-8 BOM is skipped; lines end at '\n' and a '\r' before it is white space to the
//   tokenizer, so CRLF files read as LF ones. A line is checked as it is read (Check): control
//   bytes other than tab, VT, FF and CR are "binary data", and in the strict check so is
//   malformed UTF-8.
// - Numbers are read locale-independently (std::from_chars) and a token must be a number as a
//   whole ("1.0abc" is none); an optional '+' is accepted ("+-1" is no number). A decimal that
//   underflows reads as a signed zero; one that overflows, nan and inf are reported as such.
#ifndef DFFD_SRC_IO_TEXT_H
#define DFFD_SRC_IO_TEXT_H

#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <new>
#include <string>
#include <system_error>
#include <utility>

#include "dffd/io/file.h"

namespace dffd_io {
namespace text {

// ---------------------------------------------------------------------------------------------
// Messages

// Where a problem is.
struct Where {
    enum Kind : uint8_t { File, Line, Byte };
    Kind kind = File;
    uint64_t n = 0;
    static Where file() { return {File, 0}; }
    static Where line(uint64_t l) { return {Line, l}; }
    static Where byte(uint64_t offset) { return {Byte, offset}; }
};

// The one message form of dffd_io (see the top of this file).
std::string message(const std::string& name, Where at, const std::string& what);

// A reader's report: sets the caller's message and returns false, e.g.
//     if (k < 3) return report.line(n, "face with 2 vertices (need at least 3)");
struct Report {
    const std::string& name;
    std::string& err;
    bool at(Where w, const std::string& what) const {
        err = message(name, w, what);
        return false;
    }
    bool line(uint64_t l, const std::string& what) const { return at(Where::line(l), what); }
    bool byte(uint64_t offset, const std::string& what) const { return at(Where::byte(offset), what); }
    bool file(const std::string& what) const { return at(Where::file(), what); }
};

// A token for a message: quoted, at most about 40 bytes (then "..."), control bytes and quotes
// escaped as \xNN.
std::string quote(const char* b, const char* e);
std::string num(uint64_t v);
std::string snum(int64_t v);

// A reader proper over a whole file in memory: impl(data, size, report, fresh) parses into a
// fresh output (the data never null). parse_with moves it to `out` on success and leaves `out`
// empty on failure; an exhausted heap becomes "<name>: out of memory while reading", and a
// parser that fails without a word gets "<name>: cannot read". read_with reads the file first.
template <class T, class Impl>
bool parse_with(Impl impl, const char* data, size_t size, const std::string& name, T& out, std::string& err) {
    out = T();
    err.clear();
    const Report report{name, err};
    bool ok = false;
    try {
        T fresh;
        ok = impl(data ? data : "", data ? size : 0, report, fresh);
        if (ok) out = std::move(fresh);
    } catch (const std::bad_alloc&) {
        out = T();
        err = message(name, Where::file(), "out of memory while reading");
        return false;
    }
    if (!ok && err.empty()) err = message(name, Where::file(), "cannot read");
    return ok;
}

template <class T, class Impl>
bool read_with(Impl impl, const std::string& path, T& out, std::string& err) {
    FileBytes f;
    return read_file(path, f, err) && parse_with(impl, f.chars(), f.size(), path, out, err);
}

// ---------------------------------------------------------------------------------------------
// Bytes and lines

inline bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// 3 when the data start with a UTF-8 byte order mark, else 0.
size_t bom_size(const char* d, size_t n);

size_t count_newlines(const char* b, const char* e);

// The first byte of [b, e) that is no text: a control byte other than tab, LF, VT, FF and CR,
// DEL, or (utf8) a malformed UTF-8 sequence; e if there is none. `what` gets the problem.
const char* find_bad_text(const char* b, const char* e, bool utf8, std::string& what);

// The start of a '#' comment in [b, e), or e.
inline const char* strip_comment(const char* b, const char* e) {
    const void* h = std::memchr(b, '#', static_cast<size_t>(e - b));
    return h ? static_cast<const char*>(h) : e;
}

// What a line reader checks in each line it returns.
enum class Check : uint8_t {
    None,      // nothing (a sniffer's look at the first line)
    Text,      // the whole line is UTF-8 text without control bytes (the mesh formats)
    Controls,  // no control bytes, other bytes as they come (file names: the image list)
    Content,   // no control bytes before a '#' comment, other bytes as they come (the alignment
               // formats and displacements, which always took any comment)
};

// Splits text into lines. A line that fails the check ends the reading: next() returns false
// with bad() set and the message (at that line) in the report's err.
class Lines {
public:
    Lines(const char* b, const char* e, size_t lineno = 0, Check check = Check::None,
          const Report* report = nullptr)
        : p_(b), end_(e), line_(lineno), check_(check), report_(report) {}
    // The next line [b, e), without its '\n'.
    bool next(const char*& b, const char*& e) {
        if (p_ >= end_) return false;
        const void* nl = std::memchr(p_, '\n', static_cast<size_t>(end_ - p_));
        b = p_;
        e = nl ? static_cast<const char*>(nl) : end_;
        p_ = nl ? e + 1 : end_;
        ++line_;
        return check_ == Check::None || checked(b, e);
    }
    // The next line with content: its '#' comment cut off, leading white space skipped, blank
    // lines passed over.
    bool next_content(const char*& b, const char*& e) {
        while (next(b, e)) {
            e = strip_comment(b, e);
            while (b < e && is_space(*b)) ++b;
            if (b < e) return true;
        }
        return false;
    }
    size_t line() const { return line_; }   // the line last returned (1-based)
    const char* rest() const { return p_; }  // the first byte after it
    bool bad() const { return bad_; }

private:
    bool checked(const char* b, const char* e);
    const char* p_;
    const char* end_;
    size_t line_;
    Check check_;
    const Report* report_;
    bool bad_ = false;
};

// A stream over text that knows its line, for formats that are not line by line (an XML file, a
// PNM header).
struct Cursor {
    const char* p;
    const char* end;
    size_t line = 1;
    bool done() const { return p >= end; }
    void advance(size_t k) {
        for (size_t i = 0; i < k && p < end; ++i, ++p)
            if (*p == '\n') ++line;
    }
    bool starts(const char* s) const {
        const size_t n = std::strlen(s);
        return static_cast<size_t>(end - p) >= n && std::memcmp(p, s, n) == 0;
    }
    // Past the next `s`; false (at the end) when there is none.
    bool skip_past(const char* s) {
        while (p < end && !starts(s)) advance(1);
        if (p >= end) return false;
        advance(std::strlen(s));
        return true;
    }
    template <class Pred>
    void skip_while(Pred pred) {
        while (p < end && pred(*p)) advance(1);
    }
    // White space (line ends included) and '#' comments to the end of their line.
    void skip_space_and_comments() {
        while (p < end) {
            if (*p == '#') {
                while (p < end && *p != '\n') ++p;
            } else if (is_space(*p) || *p == '\n') {
                advance(1);
            } else {
                break;
            }
        }
    }
};

// ---------------------------------------------------------------------------------------------
// Tokens

struct Tok {
    const char* b = nullptr;
    const char* e = nullptr;
    size_t size() const { return static_cast<size_t>(e - b); }
    bool is(const char* s) const {
        const size_t n = std::strlen(s);
        return size() == n && std::memcmp(b, s, n) == 0;
    }
    std::string str() const { return std::string(b, e); }
    std::string q() const { return quote(b, e); }
};

// The next white-space separated token of [p, e); false at the end.
inline bool next_tok(const char*& p, const char* e, Tok& t) {
    while (p < e && is_space(*p)) ++p;
    if (p == e) return false;
    t.b = p;
    while (p < e && !is_space(*p)) ++p;
    t.e = p;
    return true;
}

// The tokens of [b, e): the first `cap` into out; returns how many there are in all.
size_t split(const char* b, const char* e, Tok* out, size_t cap);

// The records of a line-based text format ('#' comments and blank lines skipped, a BOM, the
// Content check): each(line, tokens, count) for every line with content, with its first Cap
// tokens and the count of all. A false from each, or a bad line, stops the reading with false.
template <size_t Cap, class Each>
bool for_each_record(const char* d, size_t n, const Report& report, Each each) {
    Lines lines(d + bom_size(d, n), d + n, 0, Check::Content, &report);
    const char *b = nullptr, *e = nullptr;
    while (lines.next_content(b, e)) {
        Tok tokens[Cap];
        if (!each(lines.line(), static_cast<const Tok*>(tokens), split(b, e, tokens, Cap))) return false;
    }
    return !lines.bad();
}

// ---------------------------------------------------------------------------------------------
// Numbers

enum class Num { Ok, Bad, NonFinite, Overflow };

// For a decimal token that from_chars matched but found out of range: true when its magnitude is
// below 1 (an underflow, read as a signed zero), false when it overflows. The exponent's sign
// alone does not tell ("1" and 400 zeros then "e-10" overflows): the decimal exponent of the
// first significant digit does.
bool magnitude_below_one(const char* s, const char* e);

// A whole token as a real.
Num parse_real(const char* b, const char* e, double& v);

// Decimal digits at p, the value saturating at 2^64 - 1: the end of the digits, or nullptr when
// there are none.
inline const char* scan_uint(const char* p, const char* e, uint64_t& v) {
    const char* digits = p;
    uint64_t u = 0;
    const uint64_t max = std::numeric_limits<uint64_t>::max();
    for (; p < e; ++p) {
        const unsigned d = static_cast<unsigned>(static_cast<unsigned char>(*p)) - '0';
        if (d > 9) break;
        u = u > (max - d) / 10 ? max : u * 10 + d;
    }
    if (p == digits) return nullptr;
    v = u;
    return p;
}

// An optional '-' and decimal digits at p (the magnitude at most 2^63-1): the end of the digits,
// or nullptr when there are none or the value overflows.
inline const char* scan_int(const char* p, const char* e, long long& v) {
    const bool neg = p < e && *p == '-';
    uint64_t u = 0;
    const char* q = scan_uint(neg ? p + 1 : p, e, u);
    if (!q || u > static_cast<uint64_t>(std::numeric_limits<long long>::max())) return nullptr;
    v = neg ? -static_cast<long long>(u) : static_cast<long long>(u);
    return q;
}

// A whole token as an integer (an optional '+' or '-').
bool parse_int(const char* b, const char* e, long long& v);
// A whole token as an index: decimal digits only, at most 2^32 - 1.
bool parse_index(const char* b, const char* e, uint32_t& v);

inline bool is_number(const Tok& t) {
    double v;
    return parse_real(t.b, t.e, v) != Num::Bad;
}

// The next token of [p, e) read as a real, in one pass when it is a plain number followed by
// white space or the end (the common case); otherwise it is delimited first and parsed strictly.
// False at the end.
inline bool next_real(const char*& p, const char* e, Tok& t, double& v, Num& r) {
    while (p < e && is_space(*p)) ++p;
    if (p == e) return false;
    t.b = p;
    if (*p != '+') {
        const std::from_chars_result fr = std::from_chars(p, e, v, std::chars_format::general);
        if (fr.ec == std::errc() && (fr.ptr == e || is_space(*fr.ptr))) {
            t.e = p = fr.ptr;
            r = std::isfinite(v) ? Num::Ok : Num::NonFinite;
            return true;
        }
    }
    while (p < e && !is_space(*p)) ++p;
    t.e = p;
    r = parse_real(t.b, t.e, v);
    return true;
}

// The same for an integer token; `ok` is false when the token is not exactly an integer.
inline bool next_int(const char*& p, const char* e, Tok& t, long long& v, bool& ok) {
    while (p < e && is_space(*p)) ++p;
    if (p == e) return false;
    t.b = p;
    if (*p != '+') {
        const char* q = scan_int(p, e, v);
        if (q && (q == e || is_space(*q))) {
            t.e = p = q;
            ok = true;
            return true;
        }
    }
    while (p < e && !is_space(*p)) ++p;
    t.e = p;
    ok = parse_int(t.b, t.e, v);
    return true;
}

}  // namespace text
}  // namespace dffd_io

#endif

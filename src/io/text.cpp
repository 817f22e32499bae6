// dffd_io's text scanner (text.h).
#include "text.h"

namespace dffd_io {
namespace text {

namespace {

using u8 = unsigned char;

const char kHex[] = "0123456789abcdef";

std::string byte_str(u8 c) {
    std::string s = "0x";
    s += kHex[c >> 4];
    s += kHex[c & 15];
    return s;
}

}  // namespace

std::string num(uint64_t v) { return std::to_string(v); }
std::string snum(int64_t v) { return std::to_string(v); }

std::string message(const std::string& name, Where at, const std::string& what) {
    switch (at.kind) {
        case Where::Line: return name + ":" + num(at.n) + ": " + what;
        case Where::Byte: return name + ": byte " + num(at.n) + ": " + what;
        case Where::File: break;
    }
    return name + ": " + what;
}

std::string quote(const char* b, const char* e) {
    std::string s = "'";
    size_t n = static_cast<size_t>(e - b);
    const bool cut = n > 40;
    if (cut) {
        n = 40;
        while (n > 0 && (static_cast<u8>(b[n]) & 0xC0) == 0x80) --n;  // keep UTF-8 whole
    }
    for (size_t i = 0; i < n; ++i) {
        const u8 c = static_cast<u8>(b[i]);
        if (c < 0x20 || c == 0x7f || c == '\'') {
            s += "\\x";
            s += kHex[c >> 4];
            s += kHex[c & 15];
        } else {
            s += static_cast<char>(c);
        }
    }
    if (cut) s += "...";
    s += "'";
    return s;
}

size_t bom_size(const char* d, size_t n) {
    return (n >= 3 && static_cast<u8>(d[0]) == 0xEF && static_cast<u8>(d[1]) == 0xBB &&
            static_cast<u8>(d[2]) == 0xBF)
               ? 3
               : 0;
}

size_t count_newlines(const char* b, const char* e) {
    size_t k = 0;
    while (b < e) {
        const void* nl = std::memchr(b, '\n', static_cast<size_t>(e - b));
        if (!nl) break;
        ++k;
        b = static_cast<const char*>(nl) + 1;
    }
    return k;
}

const char* find_bad_text(const char* b, const char* e, bool utf8, std::string& what) {
    const u8* p = reinterpret_cast<const u8*>(b);
    const u8* end = reinterpret_cast<const u8*>(e);
    const uint64_t H = 0x8080808080808080ull;
    while (p < end) {
        // Fast path, 8 bytes at a time: every byte printable ASCII (0x20..0x7e) or '\n'.
        if (end - p >= 8) {
            uint64_t w;
            std::memcpy(&w, p, 8);
            if ((w & H) == 0) {  // all bytes < 0x80: the lane arithmetic below cannot carry
                const uint64_t ge20 = (w + 0x6060606060606060ull) & H;  // byte >= 0x20
                const uint64_t is7f = (w + 0x0101010101010101ull) & H;  // byte == 0x7f
                const uint64_t x = w ^ 0x0a0a0a0a0a0a0a0aull;           // '\n' -> 0
                const uint64_t nonzero =
                    (((x & 0x7f7f7f7f7f7f7f7full) + 0x7f7f7f7f7f7f7f7full) | x) & H;
                if (((ge20 & ~is7f) | (~nonzero & H)) == H) {
                    p += 8;
                    continue;
                }
            }
        }
        const u8 c = *p;
        if ((c >= 0x20 && c < 0x7f) || c == '\n' || c == '\t' || c == '\r' || c == '\v' ||
            c == '\f') {
            ++p;
            continue;
        }
        if (c < 0x80) {
            what = "binary data (control byte " + byte_str(c) + ")";
            return reinterpret_cast<const char*>(p);
        }
        if (!utf8) {
            ++p;
            continue;
        }
        // UTF-8 multi-byte sequence: lead byte, then the allowed range of the second byte.
        size_t len = 0;
        u8 lo = 0x80, hi = 0xBF;
        if (c >= 0xC2 && c <= 0xDF) {
            len = 2;
        } else if (c >= 0xE0 && c <= 0xEF) {
            len = 3;
            if (c == 0xE0) lo = 0xA0;
            if (c == 0xED) hi = 0x9F;  // no surrogates
        } else if (c >= 0xF0 && c <= 0xF4) {
            len = 4;
            if (c == 0xF0) lo = 0x90;
            if (c == 0xF4) hi = 0x8F;
        }
        bool ok = len != 0 && static_cast<size_t>(end - p) >= len && p[1] >= lo && p[1] <= hi;
        for (size_t k = 2; ok && k < len; ++k) ok = (p[k] & 0xC0) == 0x80;
        if (!ok) {
            what = "invalid UTF-8 byte " + byte_str(c) + " (not a text file?)";
            return reinterpret_cast<const char*>(p);
        }
        p += len;
    }
    return e;
}

bool Lines::checked(const char* b, const char* e) {
    const char* end = check_ == Check::Content ? strip_comment(b, e) : e;
    std::string what;
    if (find_bad_text(b, end, check_ == Check::Text, what) == end) return true;
    if (report_) report_->line(line_, what);
    bad_ = true;
    p_ = end_;
    return false;
}

size_t split(const char* b, const char* e, Tok* out, size_t cap) {
    size_t n = 0;
    Tok t;
    while (next_tok(b, e, t)) {
        if (n < cap) out[n] = t;
        ++n;
    }
    return n;
}

bool magnitude_below_one(const char* s, const char* e) {
    if (s < e && *s == '-') ++s;
    long long int_digits = 0;  // integer-part digits from the first nonzero one on
    long long lead = 0;        // decimal exponent of the first significant digit
    long long frac_pos = 0;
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
    if (s < e) {  // exponent
        ++s;
        if (s < e && (*s == '-' || *s == '+')) neg = *s++ == '-';
        for (; s < e && *s >= '0' && *s <= '9'; ++s)
            if (ex < 1000000000) ex = ex * 10 + (*s - '0');
    }
    return lead + (neg ? -ex : ex) < 0;
}

namespace {

// Past an optional '+' (not followed by a sign, nor alone): b, b + 1, or nullptr.
const char* skip_plus(const char* b, const char* e) {
    if (b == e || *b != '+') return b;
    ++b;
    return b == e || *b == '+' || *b == '-' ? nullptr : b;
}

}  // namespace

Num parse_real(const char* b, const char* e, double& v) {
    const char* s = skip_plus(b, e);
    if (!s) return Num::Bad;
    const std::from_chars_result r = std::from_chars(s, e, v, std::chars_format::general);
    if (r.ec == std::errc::invalid_argument || r.ptr != e) return Num::Bad;
    if (r.ec == std::errc::result_out_of_range) {
        if (magnitude_below_one(s, e)) {
            v = (*s == '-') ? -0.0 : 0.0;
            return Num::Ok;
        }
        return Num::Overflow;
    }
    return std::isfinite(v) ? Num::Ok : Num::NonFinite;
}

bool parse_int(const char* b, const char* e, long long& v) {
    const char* s = skip_plus(b, e);
    return s && scan_int(s, e, v) == e;
}

bool parse_index(const char* b, const char* e, uint32_t& v) {
    uint64_t u = 0;
    if (scan_uint(b, e, u) != e || u > std::numeric_limits<uint32_t>::max()) return false;
    v = static_cast<uint32_t>(u);
    return true;
}

}  // namespace text
}  // namespace dffd_io

// dffd image input: Netpbm PGM/PPM reader and writer. See pnm.h.
#include "pnm.h"

#include <cstdio>
#include <new>

#include "dffd/platform.h"

namespace dffd_io {

namespace {

bool is_ws(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; }

// A cursor over the text part of a file (the header, or a plain raster) that knows its line.
struct Scanner {
    const char* d;
    size_t n, p = 0, line = 1;
    // Skips whitespace and '#' comments (to the end of the line). The older Netpbm pages allow
    // comments anywhere in a plain file; being lenient there costs nothing.
    void skip() {
        while (p < n) {
            if (d[p] == '#') {
                while (p < n && d[p] != '\n') ++p;
            } else if (is_ws(d[p])) {
                if (d[p] == '\n') ++line;
                ++p;
            } else {
                break;
            }
        }
    }
    // A decimal number, its value held at 2^40 once past it (the callers' range checks refuse
    // it then); false when the next token is not one, with the token (quoted) for the message.
    bool number(uint64_t& v, std::string& token) {
        skip();
        const size_t s = p;
        v = 0;
        while (p < n && d[p] >= '0' && d[p] <= '9') {
            if (v < (1ull << 40)) v = v * 10 + (uint64_t)(d[p] - '0');
            ++p;
        }
        const bool digits = p > s;
        // A number must end at whitespace, a comment or the end of the data.
        size_t e = p;
        while (e < n && !is_ws(d[e]) && d[e] != '#' && e - s < 24) ++e;
        token.assign(d + s, e - s);
        if (p == n && !digits)
            token = "the end of the file";
        else
            token = "'" + token + "'";
        return digits && (p == n || is_ws(d[p]) || d[p] == '#');
    }
};

std::string at_line(const std::string& name, size_t line) { return name + ":" + std::to_string(line) + ": "; }

}  // namespace

bool parse_pnm(const char* data, size_t size, const std::string& name, PnmImage& out, std::string& err) {
    out = PnmImage();
    if (size < 2 || data[0] != 'P' || (data[1] != '2' && data[1] != '3' && data[1] != '5' && data[1] != '6')) {
        err = name + ": not a PGM or PPM image (the file must start with P2, P3, P5 or P6)";
        return false;
    }
    const bool plain = data[1] == '2' || data[1] == '3';
    const uint32_t channels = (data[1] == '3' || data[1] == '6') ? 3 : 1;
    Scanner sc{data, size};
    sc.p = 2;
    if (sc.p < size && !is_ws(data[sc.p]) && data[sc.p] != '#') {
        err = name + ": not a PGM or PPM image (no whitespace after the magic number)";
        return false;
    }
    uint64_t v[3];
    static const char* const what[3] = {"width", "height", "maxval"};
    for (int k = 0; k < 3; ++k) {
        std::string tok;
        if (!sc.number(v[k], tok)) {
            err = at_line(name, sc.line) + "expected the " + what[k] + " (a decimal number), got " + tok;
            return false;
        }
    }
    if (v[0] == 0 || v[1] == 0 || v[0] > kPnmMaxSide || v[1] > kPnmMaxSide || v[0] * v[1] > kPnmMaxPixels) {
        err = at_line(name, sc.line) + "image size " + std::to_string(v[0]) + "x" + std::to_string(v[1]) +
              (v[0] == 0 || v[1] == 0 ? " is empty" : " is too large (at most 32768 a side, 2^28 pixels)");
        return false;
    }
    if (v[2] == 0 || v[2] > 65535) {
        err = at_line(name, sc.line) + "maxval " + std::to_string(v[2]) + " out of range (1..65535)";
        return false;
    }
    out.width = (uint32_t)v[0];
    out.height = (uint32_t)v[1];
    out.channels = channels;
    out.maxval = (uint32_t)v[2];
    const size_t count = (size_t)out.width * out.height * channels;
    if (!plain) {
        // Exactly one whitespace byte separates maxval from the raster.
        if (sc.p >= size || !is_ws(data[sc.p])) {
            err = at_line(name, sc.line) + "no whitespace after maxval (file truncated?)";
            out = PnmImage();
            return false;
        }
        const size_t start = sc.p + 1, bps = out.maxval < 256 ? 1 : 2;
        if ((size - start) / bps < count) {
            err = name + ": byte " + std::to_string(start) + ": the raster of " + std::to_string(out.width) + "x" +
                  std::to_string(out.height) + (channels == 3 ? " RGB" : " grey") + " pixels needs " +
                  std::to_string(count * bps) + " bytes, " + std::to_string(size - start) +
                  " follow the header (file truncated?)";
            out = PnmImage();
            return false;
        }
        out.samples.resize(count);
        const unsigned char* r = (const unsigned char*)data + start;
        for (size_t i = 0; i < count; ++i) {
            const uint32_t s = bps == 1 ? r[i] : ((uint32_t)r[2 * i] << 8) | r[2 * i + 1];
            if (s > out.maxval) {
                err = name + ": byte " + std::to_string(start + i * bps) + ": sample " + std::to_string(s) +
                      " above maxval " + std::to_string(out.maxval);
                out = PnmImage();
                return false;
            }
            out.samples[i] = (uint16_t)s;
        }
        return true;
    }
    // A plain raster needs at least two bytes (a digit and a separator) per sample, but the last:
    // checked before the samples are allocated, so a lying header cannot make us allocate more
    // than the file could hold.
    if ((size - sc.p + 1) / 2 < count) {
        err = at_line(name, sc.line) + "the raster of " + std::to_string(out.width) + "x" + std::to_string(out.height) +
              " pixels needs " + std::to_string(count) + " samples, the file is too short for them (file truncated?)";
        out = PnmImage();
        return false;
    }
    out.samples.resize(count);
    for (size_t i = 0; i < count; ++i) {
        uint64_t s = 0;
        std::string tok;
        if (!sc.number(s, tok)) {
            err = at_line(name, sc.line) + "sample " + std::to_string(i + 1) + " of " + std::to_string(count) +
                  ": expected a decimal number, got " + tok;
            out = PnmImage();
            return false;
        }
        if (s > out.maxval) {
            err =
                at_line(name, sc.line) + "sample " + std::to_string(s) + " above maxval " + std::to_string(out.maxval);
            out = PnmImage();
            return false;
        }
        out.samples[i] = (uint16_t)s;
    }
    return true;
}

bool read_pnm(const std::string& path, PnmImage& out, std::string& err) {
    unsigned char* data = nullptr;
    size_t size = 0;
    char e[256];
    if (dffd_platform_read_file(path.c_str(), &data, &size, e, sizeof e) != 0) {
        err = path + ": " + e;
        return false;
    }
    bool ok = false;
    try {
        ok = parse_pnm((const char*)data, size, path, out, err);
    } catch (const std::bad_alloc&) {
        err = path + ": out of memory while reading";
        out = PnmImage();
    }
    dffd_platform_free(data);
    return ok;
}

bool write_pnm(const std::string& path, uint32_t width, uint32_t height, uint32_t channels, const uint8_t* pixels,
               std::string& err) {
    if (width == 0 || height == 0 || (channels != 1 && channels != 3)) {
        err = path + ": nothing to write (empty image)";
        return false;
    }
    char header[64];
    const int h = std::snprintf(header, sizeof header, "P%c\n%u %u\n255\n", channels == 3 ? '6' : '5', width, height);
    std::vector<uint8_t> bytes(header, header + h);
    bytes.insert(bytes.end(), pixels, pixels + (size_t)width * height * channels);
    char e[256];
    if (dffd_platform_write_file(path.c_str(), bytes.data(), bytes.size(), e, sizeof e) != 0) {
        err = path + ": " + e;
        return false;
    }
    return true;
}

}  // namespace dffd_io

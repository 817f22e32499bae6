// dffd_io images: Netpbm PGM/PPM reader and writer (dffd/io/pnm.h).
#include "dffd/io/pnm.h"

#include <cstdio>

#include "dffd/io/file.h"
#include "text.h"

namespace dffd_io {

namespace {

using text::num;

bool is_ws(char c) { return text::is_space(c) || c == '\n'; }

// A decimal number of the header or a plain raster (white space and '#' comments before it):
// false when the next token is not one, with the token (quoted) for the message. The number
// must end at white space, a comment or the end of the data.
bool number(text::Cursor& sc, uint64_t& v, std::string& token) {
    sc.skip_space_and_comments();
    const char* q = text::scan_uint(sc.p, sc.end, v);
    const char* e = q ? q : sc.p;
    while (e < sc.end && !is_ws(*e) && *e != '#') ++e;
    token = !q && sc.p == sc.end ? "the end of the file" : text::quote(sc.p, e);
    if (!q) return false;
    sc.p = q;
    return sc.p == sc.end || is_ws(*sc.p) || *sc.p == '#';
}

bool parse_impl(const char* data, size_t size, const text::Report& report, PnmImage& out) {
    if (size < 2 || data[0] != 'P' || (data[1] != '2' && data[1] != '3' && data[1] != '5' && data[1] != '6'))
        return report.file("not a PGM or PPM image (the file must start with P2, P3, P5 or P6)");
    const bool plain = data[1] == '2' || data[1] == '3';
    const uint32_t channels = (data[1] == '3' || data[1] == '6') ? 3 : 1;
    text::Cursor sc{data + 2, data + size};
    if (!sc.done() && !is_ws(*sc.p) && *sc.p != '#')
        return report.file("not a PGM or PPM image (no whitespace after the magic number)");
    uint64_t v[3];
    static const char* const what[3] = {"width", "height", "maxval"};
    for (int k = 0; k < 3; ++k) {
        std::string tok;
        if (!number(sc, v[k], tok))
            return report.line(sc.line, std::string("expected the ") + what[k] + " (a decimal number), got " + tok);
    }
    if (v[0] == 0 || v[1] == 0 || v[0] > kPnmMaxSide || v[1] > kPnmMaxSide || v[0] * v[1] > kPnmMaxPixels)
        return report.line(sc.line, "image size " + num(v[0]) + "x" + num(v[1]) +
                                        (v[0] == 0 || v[1] == 0 ? " is empty"
                                                                : " is too large (at most 32768 a side, 2^28 pixels)"));
    if (v[2] == 0 || v[2] > 65535) return report.line(sc.line, "maxval " + num(v[2]) + " out of range (1..65535)");
    out.width = static_cast<uint32_t>(v[0]);
    out.height = static_cast<uint32_t>(v[1]);
    out.channels = channels;
    out.maxval = static_cast<uint32_t>(v[2]);
    const size_t count = static_cast<size_t>(out.width) * out.height * channels;
    const size_t at = static_cast<size_t>(sc.p - data);
    if (!plain) {
        // Exactly one whitespace byte separates maxval from the raster.
        if (sc.done() || !is_ws(*sc.p)) return report.line(sc.line, "no whitespace after maxval (file truncated?)");
        const size_t start = at + 1, bps = out.maxval < 256 ? 1 : 2;
        if ((size - start) / bps < count)
            return report.byte(start, "the raster of " + num(out.width) + "x" + num(out.height) +
                                          (channels == 3 ? " RGB" : " grey") + " pixels needs " + num(count * bps) +
                                          " bytes, " + num(size - start) + " follow the header (file truncated?)");
        out.samples.resize(count);
        const unsigned char* r = reinterpret_cast<const unsigned char*>(data) + start;
        for (size_t i = 0; i < count; ++i) {
            const uint32_t s = bps == 1 ? r[i] : (static_cast<uint32_t>(r[2 * i]) << 8) | r[2 * i + 1];
            if (s > out.maxval)
                return report.byte(start + i * bps, "sample " + num(s) + " above maxval " + num(out.maxval));
            out.samples[i] = static_cast<uint16_t>(s);
        }
        return true;
    }
    // A plain raster needs at least two bytes (a digit and a separator) per sample, but the last:
    // checked before the samples are allocated, so a lying header cannot make us allocate more
    // than the file could hold.
    if ((size - at + 1) / 2 < count)
        return report.line(sc.line, "the raster of " + num(out.width) + "x" + num(out.height) + " pixels needs " +
                                        num(count) + " samples, the file is too short for them (file truncated?)");
    out.samples.resize(count);
    for (size_t i = 0; i < count; ++i) {
        uint64_t s = 0;
        std::string tok;
        if (!number(sc, s, tok))
            return report.line(sc.line, "sample " + num(i + 1) + " of " + num(count) +
                                            ": expected a decimal number, got " + tok);
        if (s > out.maxval) return report.line(sc.line, "sample " + num(s) + " above maxval " + num(out.maxval));
        out.samples[i] = static_cast<uint16_t>(s);
    }
    return true;
}

}  // namespace

bool parse_pnm(const char* data, size_t size, const std::string& name, PnmImage& out, std::string& err) {
    return text::parse_with(parse_impl, data, size, name, out, err);
}

bool read_pnm(const std::string& path, PnmImage& out, std::string& err) {
    return text::read_with(parse_impl, path, out, err);
}

bool write_pnm(const std::string& path, uint32_t width, uint32_t height, uint32_t channels, const uint8_t* pixels,
               std::string& err) {
    if (width == 0 || height == 0 || (channels != 1 && channels != 3)) {
        err = text::message(path, text::Where::file(), "nothing to write (empty image)");
        return false;
    }
    char header[64];
    const int h = std::snprintf(header, sizeof header, "P%c\n%u %u\n255\n", channels == 3 ? '6' : '5', width, height);
    std::vector<uint8_t> bytes(header, header + h);
    bytes.insert(bytes.end(), pixels, pixels + static_cast<size_t>(width) * height * channels);
    return write_file(path, bytes.data(), bytes.size(), err);
}

}  // namespace dffd_io

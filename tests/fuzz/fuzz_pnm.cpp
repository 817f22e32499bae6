// libFuzzer target: the Netpbm reader of `dffd texture --images` (dffd_io::parse_pnm: P2, P3,
// P5, P6, maxval up to 65535), through the image harness of fuzz_image.h.
//
// The reference decoder below follows the Netpbm format pages and dffd/io/pnm.h: "P2", "P3",
// "P5" or "P6"; white space (space, tab, CR, LF, VT, FF) or a '#' comment (to the end of its
// line) after it; width, height and maxval as decimal numbers, each preceded by white space and
// comments and ended by white space, a comment or the end of the data; 1..32768 a side, at most
// 2^28 pixels, maxval 1..65535. Raw (P5, P6): exactly one white-space byte after maxval, then
// width x height x channels samples of one byte (maxval < 256) or two, most significant first.
// Plain (P2, P3): decimal samples separated by white space. No sample above maxval; whatever
// follows the raster is ignored. It is unsure only of a '#' inside a plain raster, which the
// documentation does not mention.
//
// The generator writes such files: any of the four formats, 1 to 12 (sometimes to 64) pixels a
// side, maxval 1, 255, 256, 65535 or any, comments and runs of white space in the header,
// plain rasters wrapped at any sample, and sometimes data after the raster (a second image).
#include <string>

#include "dffd/io/pnm.h"
#include "fuzz_image.h"

namespace {

bool read(const char* data, size_t size, const std::string& name, fuzz::Decoded& out, std::string& err) {
    dffd_io::PnmImage img;
    if (!fuzz::decoded_from(dffd_io::parse_pnm(data, size, name, img, err), img, out)) return false;
    // value() scales to 0..1.
    const size_t last = out.samples.size() - 1;
    const double v = img.value(img.width - 1, img.height - 1, img.channels - 1);
    FUZZ_CHECK(v >= 0.0 && v <= 1.0 && v == out.samples[last] / static_cast<double>(out.maxval));
    return true;
}

bool white(uint8_t c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f'; }

// White space and comments from i on.
void skip(const uint8_t* d, size_t n, size_t& i) {
    while (i < n) {
        if (d[i] == '#') {
            while (i < n && d[i] != '\n') ++i;
        } else if (white(d[i])) {
            ++i;
        } else {
            return;
        }
    }
}

// A decimal number at i (saturating above 2^32), ended by white space, '#' or the end.
bool decimal(const uint8_t* d, size_t n, size_t& i, uint64_t& v) {
    const size_t start = i;
    v = 0;
    while (i < n && d[i] >= '0' && d[i] <= '9') {
        v = v > (1ull << 32) ? v : v * 10 + (d[i] - '0');
        ++i;
    }
    return i > start && (i == n || white(d[i]) || d[i] == '#');
}

fuzz::Verdict reference(const uint8_t* d, size_t n, fuzz::Decoded& out) {
    using fuzz::Verdict;
    if (n < 2 || d[0] != 'P' || (d[1] != '2' && d[1] != '3' && d[1] != '5' && d[1] != '6')) return Verdict::Invalid;
    const bool plain = d[1] == '2' || d[1] == '3';
    out.channels = d[1] == '3' || d[1] == '6' ? 3 : 1;
    size_t i = 2;
    if (i < n && !white(d[i]) && d[i] != '#') return Verdict::Invalid;
    uint64_t v[3];
    for (uint64_t& x : v) {
        skip(d, n, i);
        if (!decimal(d, n, i, x)) return Verdict::Invalid;
    }
    if (v[0] < 1 || v[1] < 1 || v[0] > 32768 || v[1] > 32768 || v[0] * v[1] > (1ull << 28)) return Verdict::Invalid;
    if (v[2] < 1 || v[2] > 65535) return Verdict::Invalid;
    out.width = static_cast<uint32_t>(v[0]);
    out.height = static_cast<uint32_t>(v[1]);
    out.maxval = static_cast<uint32_t>(v[2]);
    const uint64_t count = v[0] * v[1] * out.channels;
    if (!plain) {
        if (i >= n || !white(d[i])) return Verdict::Invalid;
        ++i;
        const uint64_t bps = out.maxval < 256 ? 1 : 2;
        if ((n - i) / bps < count) return Verdict::Invalid;
        out.samples.resize(static_cast<size_t>(count));
        for (uint64_t k = 0; k < count; ++k) {
            const uint32_t s = bps == 1 ? d[i + k] : (static_cast<uint32_t>(d[i + 2 * k]) << 8) | d[i + 2 * k + 1];
            if (s > out.maxval) return Verdict::Invalid;
            out.samples[static_cast<size_t>(k)] = static_cast<uint16_t>(s);
        }
        return Verdict::Valid;
    }
    // Each sample takes a digit and a separator: a count the data cannot hold is refused before
    // anything is allocated.
    if (count > n) return Verdict::Invalid;
    out.samples.resize(static_cast<size_t>(count));
    for (uint64_t k = 0; k < count; ++k) {
        while (i < n && white(d[i])) ++i;
        if (i < n && d[i] == '#') return Verdict::Unsure;
        uint64_t s;
        if (!decimal(d, n, i, s)) return Verdict::Invalid;
        if (i < n && d[i] == '#') return Verdict::Unsure;
        if (s > out.maxval) return Verdict::Invalid;
        out.samples[static_cast<size_t>(k)] = static_cast<uint16_t>(s);
    }
    return Verdict::Valid;
}

std::string ws(fuzz::Choices& c) {
    static const char* const s[] = {" ", "\n", " ", "\t", "\r\n", "  ", "\n\n", "\v", "\f", " \t\r\n"};
    return s[c.below(10)];
}

// White space before a header number, sometimes with comments.
std::string header_gap(fuzz::Choices& c) {
    std::string s = ws(c);
    while (c.one_in(4)) s += "#" + fuzz::comment_text(c) + "\n" + (c.one_in(2) ? ws(c) : "");
    return s;
}

void generate(fuzz::Choices& c, std::string& file, fuzz::Decoded& img) {
    static const char kMagic[] = {'2', '3', '5', '6'};
    const char magic = kMagic[c.below(4)];
    const bool plain = magic == '2' || magic == '3';
    img.channels = magic == '3' || magic == '6' ? 3 : 1;
    const uint32_t side = c.one_in(8) ? 64 : 12;
    img.width = 1 + c.below(side);
    img.height = 1 + c.below(side);
    static const uint32_t kMaxvals[] = {255, 1, 256, 65535, 15, 1023};
    img.maxval = c.one_in(4) ? 1 + c.below(65535) : kMaxvals[c.below(6)];
    file = std::string("P") + magic;
    // After the magic: white space or a comment.
    file += c.one_in(6) ? "#" + fuzz::comment_text(c) + "\n" : header_gap(c);
    file += std::to_string(img.width);
    file += header_gap(c) + std::to_string(img.height);
    file += header_gap(c) + std::to_string(img.maxval);
    const size_t count = static_cast<size_t>(img.width) * img.height * img.channels;
    img.samples.resize(count);
    for (uint16_t& s : img.samples) {
        const uint32_t k = c.below(4);
        s = static_cast<uint16_t>(k == 0 ? img.maxval : k == 1 ? 0 : c.below(img.maxval + 1));
    }
    if (!plain) {
        static const char kOne[] = {'\n', ' ', '\t', '\r'};
        file += kOne[c.below(4)];
        for (uint16_t s : img.samples) {
            if (img.maxval >= 256) file += static_cast<char>(s >> 8);
            file += static_cast<char>(s & 0xFF);
        }
    } else {
        for (uint16_t s : img.samples) file += ws(c) + (c.one_in(8) ? "0" : "") + std::to_string(s);
        if (c.one_in(2)) file += "\n";
    }
    if (c.one_in(6)) file += c.one_in(2) ? "\nP5 1 1 255\n\x01" : "\n# trailing text\n";
}

const fuzz::ImageReader kPnm = {"PNM", read, dffd_io::kPnmMaxSide, dffd_io::kPnmMaxPixels, reference, generate};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    return fuzz::run_image_target(kPnm, data, size);
}

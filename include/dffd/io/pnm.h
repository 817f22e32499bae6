// dffd_io images: Netpbm PGM and PPM (P2, P3, P5, P6), and a PPM/PGM writer.
//
// Read as the Netpbm format pages describe them: the magic number, then width, height and
// maxval as decimal numbers separated by whitespace, with '#' comments to the end of a line
// allowed anywhere in that header; then, for the raw formats (P5, P6), exactly one whitespace
// byte and the raster, one byte per sample when maxval < 256 and two (most significant first)
// otherwise; for the plain formats (P2, P3), decimal samples separated by whitespace. maxval is
// 1..65535; a sample above it is an error. Only the first image of a file is read (Netpbm
// allows several in a row): what follows its raster is ignored. Messages are
// "<name>:<line>: <what>" in a header or plain raster and "<name>: byte <offset>: <what>" in a
// raw one.
//
// For `dffd texture` (input) and `dffd render` (PPM output).
#ifndef DFFD_IO_PNM_H
#define DFFD_IO_PNM_H

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace dffd_io {

// Largest width or height, and pixel count, accepted.
constexpr uint32_t kPnmMaxSide = 1u << 15;
constexpr uint64_t kPnmMaxPixels = 1ull << 28;

struct PnmImage {
    uint32_t width = 0, height = 0;
    uint32_t channels = 0;  // 1 (PGM) or 3 (PPM)
    uint32_t maxval = 0;
    std::vector<uint16_t> samples;  // width * height * channels, rows top to bottom
    // Sample c of pixel (x, y), scaled to 0..1.
    double value(uint32_t x, uint32_t y, uint32_t c) const {
        return samples[((size_t)y * width + x) * channels + c] / (double)maxval;
    }
};

bool parse_pnm(const char* data, size_t size, const std::string& name, PnmImage& out, std::string& err);
bool read_pnm(const std::string& path, PnmImage& out, std::string& err);

// Writes an 8-bit raw PPM (P6; 3 bytes per pixel) or PGM (P5; 1 byte per pixel), atomically.
bool write_pnm(const std::string& path, uint32_t width, uint32_t height, uint32_t channels, const uint8_t* pixels,
               std::string& err);

}  // namespace dffd_io

#endif

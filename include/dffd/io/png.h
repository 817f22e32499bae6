// dffd_io images: PNG output (8-bit RGB) with the project's own zlib stream, CRC-32 and Adler-32.
//
// Written from the specifications, with no library: PNG (ISO/IEC 15948, W3C PNG 2nd edition:
// signature, IHDR/IDAT/IEND chunks, filter method 0 with its five row filters), the zlib format
// (RFC 1950: CMF/FLG header, Adler-32 trailer) and DEFLATE (RFC 1951: stored blocks, and blocks
// with the fixed Huffman codes of section 3.2.6 fed by an LZ77 matcher over a 32 KiB window).
// Renders are mostly flat background and smooth shading, which the row filters turn into runs
// of small values: the fixed codes get them to a few percent of the raw size without the
// dynamic-code machinery.
//
// Deterministic: the same pixels give the same bytes.
#ifndef DFFD_IO_PNG_H
#define DFFD_IO_PNG_H

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace dffd_io {

// CRC-32 of PNG and zlib's gzip (ISO 3309: polynomial 0xEDB88320 reflected, initial and final
// inversion). `crc` is a previous result, to continue a running CRC over several pieces.
uint32_t crc32(const uint8_t* data, size_t size, uint32_t crc = 0);
// Adler-32 (RFC 1950 section 8.2); `adler` continues a previous result (1 to start).
uint32_t adler32(const uint8_t* data, size_t size, uint32_t adler = 1);

enum class Deflate {
    Stored,  // stored blocks only (no compression): the simplest valid stream
    Fixed,   // LZ77 + the fixed Huffman codes; falls back to stored when that would be smaller
};

// A complete zlib stream (header, DEFLATE data, Adler-32) of `size` bytes.
std::vector<uint8_t> zlib_compress(const uint8_t* data, size_t size, Deflate mode);

// Largest width or height accepted, and the largest pixel count (the PNG format allows more).
constexpr uint32_t kPngMaxSide = 1u << 15;
constexpr uint64_t kPngMaxPixels = 1ull << 28;

// The PNG file of a width x height image, 3 bytes (R, G, B) per pixel, rows top to bottom.
// false (with err) for a size of 0 or beyond the limits above.
bool encode_png(uint32_t width, uint32_t height, const uint8_t* rgb, Deflate mode, std::vector<uint8_t>& out,
                std::string& err);

// Writes the PNG atomically (the platform layer's temporary file and rename). Messages start with path.
bool write_png(const std::string& path, uint32_t width, uint32_t height, const uint8_t* rgb, std::string& err);

}  // namespace dffd_io

#endif

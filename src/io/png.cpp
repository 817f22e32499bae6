// dffd_io images: PNG, zlib and DEFLATE writers. See dffd/io/png.h for the specifications
// followed.
#include "dffd/io/png.h"

#include <cstring>

#include "dffd/io/file.h"
#include "text.h"

namespace dffd_io {

namespace {

// The CRC table of the PNG specification's sample code (Annex D), built at compile time: a
// constant, not mutable state.
struct CrcTable {
    uint32_t v[256];
};

constexpr CrcTable make_crc_table() {
    CrcTable t{};
    for (uint32_t n = 0; n < 256; ++n) {
        uint32_t c = n;
        for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
        t.v[n] = c;
    }
    return t;
}

constexpr CrcTable kCrcTable = make_crc_table();

// DEFLATE writes its fields least significant bit first, and Huffman codes most significant bit
// first (RFC 1951 section 3.1.1): codes are reversed before they go into the LSB-first stream.
class BitWriter {
public:
    explicit BitWriter(std::vector<uint8_t>& out) : out_(out) {}
    void put(uint32_t bits, unsigned n) {
        acc_ |= (uint64_t)bits << nbits_;
        nbits_ += n;
        while (nbits_ >= 8) {
            out_.push_back((uint8_t)(acc_ & 0xffu));
            acc_ >>= 8;
            nbits_ -= 8;
        }
    }
    void put_code(uint32_t code, unsigned len) {
        uint32_t r = 0;
        for (unsigned k = 0; k < len; ++k) r |= ((code >> k) & 1u) << (len - 1 - k);
        put(r, len);
    }
    void align() {
        if (nbits_) put(0, 8 - nbits_);
    }

private:
    std::vector<uint8_t>& out_;
    uint64_t acc_ = 0;
    unsigned nbits_ = 0;
};

// Length codes 257..285 and distance codes 0..29: base values and extra bits (RFC 1951 3.2.5).
constexpr uint16_t kLengthBase[29] = {3,  4,  5,  6,  7,  8,  9,  10, 11,  13,  15,  17,  19,  23, 27,
                                      31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195, 227, 258};
constexpr uint8_t kLengthExtra[29] = {0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2,
                                      2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0};
constexpr uint16_t kDistBase[30] = {1,    2,    3,    4,    5,    7,    9,    13,    17,    25,
                                    33,   49,   65,   97,   129,  193,  257,  385,   513,   769,
                                    1025, 1537, 2049, 3073, 4097, 6145, 8193, 12289, 16385, 24577};
constexpr uint8_t kDistExtra[30] = {0, 0, 0, 0, 1, 1, 2, 2,  3,  3,  4,  4,  5,  5,  6,
                                    6, 7, 7, 8, 8, 9, 9, 10, 10, 11, 11, 12, 12, 13, 13};

// The fixed literal/length code (RFC 1951 3.2.6).
void put_fixed_symbol(BitWriter& bw, unsigned s) {
    if (s < 144)
        bw.put_code(0x30u + s, 8);
    else if (s < 256)
        bw.put_code(0x190u + (s - 144), 9);
    else if (s < 280)
        bw.put_code(s - 256, 7);
    else
        bw.put_code(0xC0u + (s - 280), 8);
}

void put_match(BitWriter& bw, unsigned length, unsigned distance) {
    unsigned li = 28;
    while (kLengthBase[li] > length) --li;
    put_fixed_symbol(bw, 257 + li);
    if (kLengthExtra[li]) bw.put(length - kLengthBase[li], kLengthExtra[li]);
    unsigned di = 29;
    while (kDistBase[di] > distance) --di;
    bw.put_code(di, 5);  // the fixed distance code: 5 bits, the code's value
    if (kDistExtra[di]) bw.put(distance - kDistBase[di], kDistExtra[di]);
}

void deflate_stored(const uint8_t* data, size_t size, std::vector<uint8_t>& out) {
    BitWriter bw(out);
    size_t at = 0;
    do {
        const size_t len = size - at < 65535 ? size - at : 65535;
        const bool last = at + len == size;
        bw.put(last ? 1u : 0u, 1);
        bw.put(0, 2);  // BTYPE 00: no compression
        bw.align();
        out.push_back((uint8_t)(len & 0xff));
        out.push_back((uint8_t)(len >> 8));
        out.push_back((uint8_t)(~len & 0xff));
        out.push_back((uint8_t)((~len >> 8) & 0xff));
        out.insert(out.end(), data + at, data + at + len);
        at += len;
    } while (at < size);
}

// One final block with the fixed codes. Matches come from hash chains over the last 32 KiB
// (3-byte hashes, at most kMaxChain candidates, the longest match taken greedily): simple, and
// for filtered image rows the first candidate is usually a full 258-byte match.
void deflate_fixed(const uint8_t* data, size_t size, std::vector<uint8_t>& out) {
    constexpr size_t kWindow = 32768, kMaxMatch = 258;
    constexpr unsigned kHashBits = 15, kMaxChain = 48;
    std::vector<int64_t> head((size_t)1 << kHashBits, -1), prev(kWindow, -1);
    auto hash = [&](size_t i) {
        const uint32_t v = ((uint32_t)data[i] << 16) | ((uint32_t)data[i + 1] << 8) | data[i + 2];
        return (size_t)((v * 2654435761u) >> (32 - kHashBits));
    };
    auto insert = [&](size_t i) {
        if (i + 3 > size) return;
        const size_t h = hash(i);
        prev[i & (kWindow - 1)] = head[h];
        head[h] = (int64_t)i;
    };
    BitWriter bw(out);
    bw.put(1, 1);  // BFINAL
    bw.put(1, 2);  // BTYPE 01: fixed Huffman codes
    size_t i = 0;
    while (i < size) {
        size_t best_len = 0, best_dist = 0;
        if (i + 3 <= size) {
            const size_t max_len = size - i < kMaxMatch ? size - i : kMaxMatch;
            int64_t cand = head[hash(i)];
            for (unsigned chain = 0; cand >= 0 && i - (size_t)cand <= kWindow && chain < kMaxChain; ++chain) {
                const size_t c = (size_t)cand;
                if (data[c + best_len] == data[i + best_len]) {
                    size_t l = 0;
                    while (l < max_len && data[c + l] == data[i + l]) ++l;
                    if (l > best_len) {
                        best_len = l;
                        best_dist = i - c;
                        if (l == max_len) break;
                    }
                }
                const int64_t next = prev[c & (kWindow - 1)];
                if (next >= cand) break;  // the slot was reused by a newer position: the chain ends
                cand = next;
            }
        }
        if (best_len >= 3) {
            put_match(bw, (unsigned)best_len, (unsigned)best_dist);
            for (size_t k = 0; k < best_len; ++k) insert(i + k);
            i += best_len;
        } else {
            put_fixed_symbol(bw, data[i]);
            insert(i);
            ++i;
        }
    }
    put_fixed_symbol(bw, 256);  // end of block
    bw.align();
}

void put_be32(std::vector<uint8_t>& out, uint32_t v) {
    out.push_back((uint8_t)(v >> 24));
    out.push_back((uint8_t)((v >> 16) & 0xff));
    out.push_back((uint8_t)((v >> 8) & 0xff));
    out.push_back((uint8_t)(v & 0xff));
}

void put_chunk(std::vector<uint8_t>& out, const char type[4], const uint8_t* data, size_t size) {
    put_be32(out, (uint32_t)size);
    const size_t at = out.size();
    out.insert(out.end(), type, type + 4);
    if (size) out.insert(out.end(), data, data + size);
    put_be32(out, crc32(out.data() + at, size + 4));
}

int paeth(int a, int b, int c) {
    const int p = a + b - c;
    const int pa = p > a ? p - a : a - p, pb = p > b ? p - b : b - p, pc = p > c ? p - c : c - p;
    if (pa <= pb && pa <= pc) return a;
    return pb <= pc ? b : c;
}

}  // namespace

uint32_t crc32(const uint8_t* data, size_t size, uint32_t crc) {
    uint32_t c = crc ^ 0xffffffffu;
    for (size_t i = 0; i < size; ++i) c = kCrcTable.v[(c ^ data[i]) & 0xffu] ^ (c >> 8);
    return c ^ 0xffffffffu;
}

uint32_t adler32(const uint8_t* data, size_t size, uint32_t adler) {
    constexpr uint32_t kMod = 65521;
    uint32_t s1 = adler & 0xffffu, s2 = adler >> 16;
    // 5552 bytes is the longest run whose sums cannot overflow 32 bits before the reduction.
    while (size) {
        const size_t n = size < 5552 ? size : 5552;
        for (size_t i = 0; i < n; ++i) {
            s1 += data[i];
            s2 += s1;
        }
        s1 %= kMod;
        s2 %= kMod;
        data += n;
        size -= n;
    }
    return (s2 << 16) | s1;
}

std::vector<uint8_t> zlib_compress(const uint8_t* data, size_t size, Deflate mode) {
    std::vector<uint8_t> out;
    // CMF 0x78: method 8 (deflate), a 32 KiB window; FLG 0x01 makes CMF * 256 + FLG a multiple of
    // 31, with no preset dictionary and level 0 ("fastest"), which is only informative.
    out.push_back(0x78);
    out.push_back(0x01);
    if (mode == Deflate::Fixed) {
        deflate_fixed(data, size, out);
        const size_t stored = size + 5 * (size / 65535 + 1);
        if (out.size() - 2 > stored) {  // incompressible: stored blocks are smaller
            out.resize(2);
            deflate_stored(data, size, out);
        }
    } else {
        deflate_stored(data, size, out);
    }
    put_be32(out, adler32(data, size));
    return out;
}

bool encode_png(uint32_t width, uint32_t height, const uint8_t* rgb, Deflate mode, std::vector<uint8_t>& out,
                std::string& err) {
    out.clear();
    if (width == 0 || height == 0 || width > kPngMaxSide || height > kPngMaxSide ||
        (uint64_t)width * height > kPngMaxPixels) {
        err = "image size " + std::to_string(width) + "x" + std::to_string(height) + " is empty or too large";
        return false;
    }
    // Each row: a filter byte, then the row under the filter (PNG section 9) that gives the
    // smallest sum of absolute values taken as signed bytes, the specification's suggested
    // heuristic. Bytes to the left of the row and above the first row are zero.
    const size_t stride = 3 * (size_t)width;
    std::vector<uint8_t> raw((stride + 1) * height), trial(stride);
    std::vector<uint8_t> zero(stride, 0);
    for (uint32_t y = 0; y < height; ++y) {
        const uint8_t* row = rgb + y * stride;
        const uint8_t* up = y ? rgb + (y - 1) * stride : zero.data();
        uint8_t* dst = raw.data() + y * (stride + 1);
        uint64_t best_cost = ~0ull;
        for (int type = 0; type < 5; ++type) {
            uint64_t cost = 0;
            for (size_t i = 0; i < stride; ++i) {
                const int x = row[i], a = i >= 3 ? row[i - 3] : 0, b = up[i], c = i >= 3 ? up[i - 3] : 0;
                int pred = 0;
                switch (type) {
                    case 1:
                        pred = a;
                        break;
                    case 2:
                        pred = b;
                        break;
                    case 3:
                        pred = (a + b) / 2;
                        break;
                    case 4:
                        pred = paeth(a, b, c);
                        break;
                    default:
                        break;
                }
                const uint8_t f = (uint8_t)((x - pred) & 0xff);
                trial[i] = f;
                cost += f < 128 ? f : 256u - f;
            }
            if (cost < best_cost) {
                best_cost = cost;
                dst[0] = (uint8_t)type;
                std::memcpy(dst + 1, trial.data(), stride);
            }
        }
    }
    static const uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
    out.assign(kSignature, kSignature + 8);
    uint8_t ihdr[13];
    for (int k = 0; k < 4; ++k) {
        ihdr[k] = (uint8_t)((width >> (24 - 8 * k)) & 0xff);
        ihdr[4 + k] = (uint8_t)((height >> (24 - 8 * k)) & 0xff);
    }
    ihdr[8] = 8;   // bit depth
    ihdr[9] = 2;   // colour type 2: truecolour (RGB)
    ihdr[10] = 0;  // compression method 0: zlib
    ihdr[11] = 0;  // filter method 0: the five adaptive filters
    ihdr[12] = 0;  // no interlace
    put_chunk(out, "IHDR", ihdr, sizeof ihdr);
    const std::vector<uint8_t> z = zlib_compress(raw.data(), raw.size(), mode);
    // A chunk holds at most 2^31 - 1 bytes; the limits above keep the stream below that, and
    // 1 MiB chunks keep any reader's buffer small.
    for (size_t at = 0; at < z.size(); at += (size_t)1 << 20) {
        const size_t n = z.size() - at < ((size_t)1 << 20) ? z.size() - at : (size_t)1 << 20;
        put_chunk(out, "IDAT", z.data() + at, n);
    }
    put_chunk(out, "IEND", nullptr, 0);
    return true;
}

bool write_png(const std::string& path, uint32_t width, uint32_t height, const uint8_t* rgb, std::string& err) {
    std::vector<uint8_t> bytes;
    if (!encode_png(width, height, rgb, Deflate::Fixed, bytes, err)) {
        err = text::message(path, text::Where::file(), err);
        return false;
    }
    return write_file(path, bytes.data(), bytes.size(), err);
}

}  // namespace dffd_io

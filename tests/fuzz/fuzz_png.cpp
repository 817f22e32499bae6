// libFuzzer target: the PNG reader of `dffd texture --images` and `dffd render`'s texture maps
// (dffd_io::parse_png, through libpng), through the image harness of fuzz_image.h.
//
// No reference decoder (none independent of libpng here); the oracle against false failures is
// the generator. It writes valid PNGs two ways and the reader must give back exactly their image:
//   - the project's own encoder (dffd_io::encode_png: 8-bit RGB, stored or fixed-Huffman
//     DEFLATE, its five row filters), which shares no code with libpng's reader;
//   - libpng's writer for what the project does not write: grey at 1, 2, 4, 8 and 16 bits, grey
//     with alpha, RGB and RGBA at 8 and 16 bits, palettes of 1..8 bits, Adam7 interlacing; the
//     image expected is the one dffd/io/image.h documents (alpha dropped, not composited;
//     palettes and low-depth grey expanded to 8 bits, the grey levels scaled as libpng does,
//     v * 255 / (2^depth - 1); 16-bit samples kept, maxval 65535).
// Sizes 1 to 24 pixels a side (sometimes to 70).
#include <png.h>

#include <string>
#include <vector>

#include "dffd/io/image.h"
#include "dffd/io/png.h"
#include "fuzz_image.h"

namespace {

bool read(const char* data, size_t size, const std::string& name, fuzz::Decoded& out, std::string& err) {
    dffd_io::PnmImage img;
    if (!fuzz::decoded_from(dffd_io::parse_png(data, size, name, img, err), img, out)) return false;
    // parse_image tells PNG by content and gives the same.
    dffd_io::PnmImage again;
    std::string e2;
    FUZZ_CHECK(dffd_io::parse_image(data, size, name, again, e2));
    FUZZ_CHECK(again.samples == img.samples && again.width == img.width && again.channels == img.channels);
    return true;
}

void sink(png_structp p, png_bytep d, size_t n) {
    static_cast<std::string*>(png_get_io_ptr(p))->append(reinterpret_cast<const char*>(d), n);
}
void no_flush(png_structp) {}

// libpng's writer in a frame of plain data (its errors longjmp here): false when it failed.
bool libpng_write(std::string* file, uint32_t w, uint32_t h, int depth, int type, bool interlace,
                  const png_color* palette, int n_palette, png_bytep* rows) {
    png_structp p = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    png_infop info = p ? png_create_info_struct(p) : nullptr;
    if (!p || !info) return false;
    if (setjmp(png_jmpbuf(p))) {
        png_destroy_write_struct(&p, &info);
        return false;
    }
    png_set_write_fn(p, file, sink, no_flush);
    png_set_IHDR(p, info, w, h, depth, type, interlace ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    if (n_palette) png_set_PLTE(p, info, palette, n_palette);
    png_write_info(p, info);
    png_write_image(p, rows);
    png_write_end(p, nullptr);
    png_destroy_write_struct(&p, &info);
    return true;
}

void generate(fuzz::Choices& c, std::string& file, fuzz::Decoded& img) {
    const uint32_t w = 1 + c.below(c.one_in(8) ? 70 : 24), h = 1 + c.below(c.one_in(8) ? 70 : 24);
    img = fuzz::Decoded();
    img.width = w;
    img.height = h;
    const uint32_t how = c.below(2);
    if (how == 0) {  // the project's encoder
        std::vector<uint8_t> rgb(3 * (size_t)w * h);
        const uint32_t pattern = c.below(3);
        for (size_t i = 0; i < rgb.size(); ++i)
            rgb[i] = pattern == 0 ? c.byte() : pattern == 1 ? (uint8_t)(i * 7 / 3) : (uint8_t)((i / 3) % w * 9);
        std::vector<uint8_t> out;
        std::string err;
        FUZZ_CHECK(dffd_io::encode_png(w, h, rgb.data(), c.below(2) ? dffd_io::Deflate::Fixed : dffd_io::Deflate::Stored,
                                       out, err));
        file.assign(out.begin(), out.end());
        img.channels = 3;
        img.maxval = 255;
        img.samples.assign(rgb.begin(), rgb.end());
        return;
    }
    // libpng's writer: a colour type and a depth it allows.
    static const int kTypes[] = {PNG_COLOR_TYPE_GRAY, PNG_COLOR_TYPE_GRAY_ALPHA, PNG_COLOR_TYPE_RGB,
                                 PNG_COLOR_TYPE_RGB_ALPHA, PNG_COLOR_TYPE_PALETTE};
    const int type = kTypes[c.below(5)];
    int depth = 8;
    if (type == PNG_COLOR_TYPE_GRAY) depth = 1 << c.below(5);                     // 1 .. 16
    if (type == PNG_COLOR_TYPE_PALETTE) depth = 1 << c.below(4);                  // 1 .. 8
    if (type != PNG_COLOR_TYPE_GRAY && type != PNG_COLOR_TYPE_PALETTE) depth = c.below(2) ? 16 : 8;
    const int in_channels = type == PNG_COLOR_TYPE_GRAY ? 1 : type == PNG_COLOR_TYPE_GRAY_ALPHA ? 2
                            : type == PNG_COLOR_TYPE_RGB ? 3 : type == PNG_COLOR_TYPE_RGB_ALPHA ? 4 : 1;
    const bool interlace = c.one_in(3);
    const uint32_t top = (1u << depth) - 1;
    // Samples: one per channel, 0..top (a palette index below the palette's size).
    std::vector<png_color> palette;
    if (type == PNG_COLOR_TYPE_PALETTE) {
        const uint32_t n = 1 + c.below(top + 1 > 256 ? 256 : top + 1);
        for (uint32_t i = 0; i < n; ++i) palette.push_back({c.byte(), c.byte(), c.byte()});
    }
    std::vector<uint32_t> s((size_t)w * h * in_channels);
    for (uint32_t& v : s) {
        const uint32_t lim = type == PNG_COLOR_TYPE_PALETTE ? (uint32_t)palette.size() : top + 1;
        v = depth == 16 ? (uint32_t)((c.byte() << 8) | c.byte()) % lim : c.below(lim);
    }
    // The rows as libpng wants them: packed below 8 bits, big-endian 16-bit.
    const size_t rowbytes = ((size_t)w * in_channels * depth + 7) / 8;
    std::vector<png_byte> raster(rowbytes * h, 0);
    for (uint32_t y = 0; y < h; ++y)
        for (uint32_t i = 0; i < w * (uint32_t)in_channels; ++i) {
            const uint32_t v = s[(size_t)y * w * in_channels + i];
            png_byte* row = raster.data() + y * rowbytes;
            if (depth == 16) {
                row[2 * i] = (png_byte)(v >> 8);
                row[2 * i + 1] = (png_byte)v;
            } else if (depth == 8) {
                row[i] = (png_byte)v;
            } else {
                const size_t bit = (size_t)i * depth;
                row[bit / 8] |= (png_byte)(v << (8 - depth - bit % 8));
            }
        }
    std::vector<png_bytep> rows(h);
    for (uint32_t y = 0; y < h; ++y) rows[y] = raster.data() + y * rowbytes;
    file.clear();
    if (!libpng_write(&file, w, h, depth, type, interlace, palette.data(), (int)palette.size(), rows.data()))
        FUZZ_FAIL("libpng's writer failed on a valid image");
    // The image expected.
    const bool colour = type == PNG_COLOR_TYPE_RGB || type == PNG_COLOR_TYPE_RGB_ALPHA || type == PNG_COLOR_TYPE_PALETTE;
    img.channels = colour ? 3 : 1;
    img.maxval = depth == 16 ? 65535 : 255;
    for (size_t px = 0; px < (size_t)w * h; ++px) {
        const uint32_t* v = &s[px * in_channels];
        if (type == PNG_COLOR_TYPE_PALETTE) {
            const png_color& pc = palette[v[0]];
            img.samples.insert(img.samples.end(), {pc.red, pc.green, pc.blue});
        } else if (colour) {
            img.samples.insert(img.samples.end(), {(uint16_t)v[0], (uint16_t)v[1], (uint16_t)v[2]});
        } else {
            img.samples.push_back((uint16_t)(depth < 8 ? v[0] * 255 / top : v[0]));
        }
    }
}

const fuzz::ImageReader kPng = {"PNG", read, dffd_io::kPnmMaxSide, dffd_io::kPnmMaxPixels, nullptr, generate};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    return fuzz::run_image_target(kPng, data, size);
}

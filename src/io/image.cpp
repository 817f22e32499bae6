// dffd_io images in (dffd/io/image.h): PNG through libpng, JPEG through libjpeg, Netpbm through
// pnm.cpp, told apart by content.
//
// Both libraries report errors by longjmp. No C++ object with a destructor lives in a frame that
// a longjmp crosses: each library call sequence runs in a function of plain data (a header pass,
// then a raster pass into memory allocated between them), and the messages go into fixed
// buffers.
#include "dffd/io/image.h"

#include <csetjmp>
#include <cstdio>
#include <cstring>

#include "dffd/io/file.h"
#include "text.h"

#if DFFD_HAVE_PNG
#include <png.h>
#endif
#if DFFD_HAVE_JPEG
#include <jpeglib.h>
#endif

namespace dffd_io {

namespace {

bool fail(const std::string& name, const std::string& what, PnmImage& out, std::string& err) {
    out = PnmImage();
    err = text::message(name, text::Where::file(), what);
    return false;
}

#if DFFD_HAVE_PNG || DFFD_HAVE_JPEG
bool size_ok(uint64_t w, uint64_t h) {
    return w >= 1 && h >= 1 && w <= kPnmMaxSide && h <= kPnmMaxSide && w * h <= kPnmMaxPixels;
}

std::string size_problem(uint64_t w, uint64_t h) {
    return "image size " + text::num(w) + "x" + text::num(h) + " out of range (1.." + text::num(kPnmMaxSide) +
           " a side, at most " + text::num(kPnmMaxPixels) + " pixels)";
}
#endif

#if DFFD_HAVE_PNG
// ---------------------------------------------------------------------------------------------
// PNG

struct PngRead {
    const unsigned char* data;
    size_t size, pos;
    char message[256];
    char warning[160];  // the last warning: libpng says why in a warning before "Invalid IHDR data"
    jmp_buf jump;
    png_structp png;
    png_infop info;
    // The header pass's findings.
    png_uint_32 width, height;
    int channels, depth;
    size_t rowbytes;
};

void png_fail(png_structp png, png_const_charp msg) {
    PngRead* r = static_cast<PngRead*>(png_get_error_ptr(png));
    if (r->warning[0])
        std::snprintf(r->message, sizeof r->message, "%s (%s)", msg ? msg : "error", r->warning);
    else
        std::snprintf(r->message, sizeof r->message, "%s", msg ? msg : "error");
    longjmp(r->jump, 1);
}

// Ancillary problems leave the image right; the text is kept for an error that follows.
void png_warn(png_structp png, png_const_charp msg) {
    PngRead* r = static_cast<PngRead*>(png_get_error_ptr(png));
    std::snprintf(r->warning, sizeof r->warning, "%s", msg ? msg : "");
}

void png_feed(png_structp png, png_bytep out, size_t n) {
    PngRead* r = static_cast<PngRead*>(png_get_io_ptr(png));
    if (r->size - r->pos < n) {
        std::snprintf(r->message, sizeof r->message, "file truncated (%zu bytes, more expected)", r->size);
        longjmp(r->jump, 1);
    }
    std::memcpy(out, r->data + r->pos, n);
    r->pos += n;
}

// The header and the transforms; false with r.message.
bool png_header(PngRead& r) {
    if (setjmp(r.jump)) return false;
    png_set_read_fn(r.png, &r, png_feed);
    png_set_user_limits(r.png, kPnmMaxSide, kPnmMaxSide);
    png_set_chunk_malloc_max(r.png, 64u << 20);
    png_read_info(r.png, r.info);
    const png_uint_32 w = png_get_image_width(r.png, r.info), h = png_get_image_height(r.png, r.info);
    if (!size_ok(w, h)) {
        std::snprintf(r.message, sizeof r.message, "%s", size_problem(w, h).c_str());
        return false;
    }
    const int type = png_get_color_type(r.png, r.info);
    const int depth = png_get_bit_depth(r.png, r.info);
    // DEFLATE cannot compress more than 1032 to 1: a header whose raster could not fit in the
    // file is a lie or a truncation, refused before the raster is allocated.
    const uint64_t raw = (uint64_t)h * ((uint64_t)png_get_rowbytes(r.png, r.info) + 1);
    if (raw > 1100ull * r.size + 65536) {
        std::snprintf(r.message, sizeof r.message,
                      "the file (%zu bytes) is too small for a %ux%u image (truncated, or the header is wrong)", r.size,
                      (unsigned)w, (unsigned)h);
        return false;
    }
    if (type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(r.png);
    if (type == PNG_COLOR_TYPE_GRAY && depth < 8) png_set_expand_gray_1_2_4_to_8(r.png);
    if (type & PNG_COLOR_MASK_ALPHA) png_set_strip_alpha(r.png);
    (void)png_set_interlace_handling(r.png);
    png_read_update_info(r.png, r.info);
    r.width = w;
    r.height = h;
    r.channels = png_get_channels(r.png, r.info);
    r.depth = png_get_bit_depth(r.png, r.info);
    r.rowbytes = png_get_rowbytes(r.png, r.info);
    if ((r.channels != 1 && r.channels != 3) || (r.depth != 8 && r.depth != 16) ||
        r.rowbytes != (size_t)w * (size_t)r.channels * (size_t)(r.depth / 8)) {
        std::snprintf(r.message, sizeof r.message, "unsupported layout after expansion (%d channels, %d bits)",
                      r.channels, r.depth);
        return false;
    }
    return true;
}

bool png_raster(PngRead& r, unsigned char* raster, png_bytep* rows) {
    if (setjmp(r.jump)) return false;
    for (png_uint_32 y = 0; y < r.height; ++y) rows[y] = raster + (size_t)y * r.rowbytes;
    png_read_image(r.png, rows);
    png_read_end(r.png, nullptr);
    return true;
}
#endif

#if DFFD_HAVE_JPEG
// ---------------------------------------------------------------------------------------------
// JPEG

struct JpegRead {
    jpeg_error_mgr pub;  // first: libjpeg's pointer to it is a pointer to this
    jmp_buf jump;
    char message[JMSG_LENGTH_MAX + 64];
    jpeg_decompress_struct cinfo;
    uint32_t width, height;
    int channels;
};

void jpeg_fail(j_common_ptr c) {
    JpegRead* r = reinterpret_cast<JpegRead*>(c->err);
    char buf[JMSG_LENGTH_MAX];
    (*c->err->format_message)(c, buf);
    std::snprintf(r->message, sizeof r->message, "%s", buf);
    longjmp(r->jump, 1);
}

// Warnings (level -1) are corrupt data libjpeg would paper over: errors here. Trace messages
// (levels >= 0) are ignored.
void jpeg_message(j_common_ptr c, int level) {
    if (level < 0) jpeg_fail(c);
}

bool jpeg_header(JpegRead& r, const unsigned char* data, size_t size) {
    if (setjmp(r.jump)) return false;
    jpeg_mem_src(&r.cinfo, data, static_cast<unsigned long>(size));
    (void)jpeg_read_header(&r.cinfo, TRUE);
    const J_COLOR_SPACE cs = r.cinfo.jpeg_color_space;
    if (cs == JCS_CMYK || cs == JCS_YCCK) {
        std::snprintf(r.message, sizeof r.message, "CMYK/YCCK images are not supported (need grey or RGB)");
        return false;
    }
    if (!size_ok(r.cinfo.image_width, r.cinfo.image_height)) {
        std::snprintf(r.message, sizeof r.message, "%s",
                      size_problem(r.cinfo.image_width, r.cinfo.image_height).c_str());
        return false;
    }
    // Every 8x8 block takes at least one bit (its DC code): a header naming more pixels than the
    // data could hold is a lie or a truncation, refused before the raster is allocated.
    if ((uint64_t)r.cinfo.image_width * r.cinfo.image_height > 1024ull * size + 65536) {
        std::snprintf(r.message, sizeof r.message,
                      "the file (%zu bytes) is too small for a %ux%u image (truncated, or the header is wrong)", size,
                      (unsigned)r.cinfo.image_width, (unsigned)r.cinfo.image_height);
        return false;
    }
    r.cinfo.out_color_space = cs == JCS_GRAYSCALE ? JCS_GRAYSCALE : JCS_RGB;
    jpeg_start_decompress(&r.cinfo);
    r.width = r.cinfo.output_width;
    r.height = r.cinfo.output_height;
    r.channels = r.cinfo.output_components;
    if ((r.channels != 1 && r.channels != 3) || !size_ok(r.width, r.height)) {
        std::snprintf(r.message, sizeof r.message, "unsupported output (%d components)", r.channels);
        return false;
    }
    return true;
}

bool jpeg_raster(JpegRead& r, unsigned char* raster) {
    if (setjmp(r.jump)) return false;
    const size_t stride = (size_t)r.width * (size_t)r.channels;
    while (r.cinfo.output_scanline < r.cinfo.output_height) {
        JSAMPROW row = raster + (size_t)r.cinfo.output_scanline * stride;
        if (jpeg_read_scanlines(&r.cinfo, &row, 1) != 1) {
            std::snprintf(r.message, sizeof r.message, "no scanline decoded");
            return false;
        }
    }
    jpeg_finish_decompress(&r.cinfo);
    return true;
}
#endif

}  // namespace

ImageFormat sniff_image(const char* data, size_t size) {
    static const unsigned char kPng[8] = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
    if (size >= 8 && std::memcmp(data, kPng, 8) == 0) return ImageFormat::Png;
    const unsigned char* u = reinterpret_cast<const unsigned char*>(data);
    if (size >= 3 && u[0] == 0xFF && u[1] == 0xD8 && u[2] == 0xFF) return ImageFormat::Jpeg;
    return ImageFormat::Pnm;
}

bool image_format_available(ImageFormat f) {
    switch (f) {
        case ImageFormat::Pnm: return true;
        case ImageFormat::Png: return DFFD_HAVE_PNG != 0;
        case ImageFormat::Jpeg: return DFFD_HAVE_JPEG != 0;
    }
    return false;
}

bool parse_png(const char* data, size_t size, const std::string& name, PnmImage& out, std::string& err) {
    out = PnmImage();
#if DFFD_HAVE_PNG
    if (sniff_image(data, size) != ImageFormat::Png) return fail(name, "PNG: no PNG signature", out, err);
    PngRead r{};
    r.data = reinterpret_cast<const unsigned char*>(data);
    r.size = size;
    r.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &r, png_fail, png_warn);
    if (!r.png) return fail(name, "PNG: out of memory", out, err);
    r.info = png_create_info_struct(r.png);
    if (!r.info) {
        png_destroy_read_struct(&r.png, nullptr, nullptr);
        return fail(name, "PNG: out of memory", out, err);
    }
    bool ok = png_header(r);
    PnmImage img;
    std::vector<unsigned char> raster;
    std::vector<png_bytep> rows;
    if (ok) {
        raster.resize(r.rowbytes * r.height);
        rows.resize(r.height);
        ok = png_raster(r, raster.data(), rows.data());
    }
    png_destroy_read_struct(&r.png, &r.info, nullptr);
    if (!ok) return fail(name, std::string("PNG: ") + r.message, out, err);
    img.width = r.width;
    img.height = r.height;
    img.channels = static_cast<uint32_t>(r.channels);
    img.maxval = r.depth == 16 ? 65535 : 255;
    const size_t n = (size_t)r.width * r.height * (size_t)r.channels;
    img.samples.resize(n);
    for (size_t i = 0; i < n; ++i)
        img.samples[i] = r.depth == 16 ? static_cast<uint16_t>((raster[2 * i] << 8) | raster[2 * i + 1])
                                       : static_cast<uint16_t>(raster[i]);
    out = std::move(img);
    return true;
#else
    (void)data;
    (void)size;
    return fail(name, "PNG input needs libpng (this build has none: install libpng-dev and rebuild)", out, err);
#endif
}

bool parse_jpeg(const char* data, size_t size, const std::string& name, PnmImage& out, std::string& err) {
    out = PnmImage();
#if DFFD_HAVE_JPEG
    if (sniff_image(data, size) != ImageFormat::Jpeg) return fail(name, "JPEG: no start-of-image marker", out, err);
    JpegRead r{};
    r.cinfo.err = jpeg_std_error(&r.pub);
    r.pub.error_exit = jpeg_fail;
    r.pub.emit_message = jpeg_message;
    jpeg_create_decompress(&r.cinfo);
    bool ok = jpeg_header(r, reinterpret_cast<const unsigned char*>(data), size);
    std::vector<unsigned char> raster;
    if (ok) {
        raster.resize((size_t)r.width * r.height * (size_t)r.channels);
        ok = jpeg_raster(r, raster.data());
    }
    jpeg_destroy_decompress(&r.cinfo);
    if (!ok) return fail(name, std::string("JPEG: ") + r.message, out, err);
    PnmImage img;
    img.width = r.width;
    img.height = r.height;
    img.channels = static_cast<uint32_t>(r.channels);
    img.maxval = 255;
    img.samples.assign(raster.begin(), raster.end());
    out = std::move(img);
    return true;
#else
    (void)data;
    (void)size;
    return fail(name, "JPEG input needs libjpeg (this build has none: install libjpeg-dev and rebuild)", out, err);
#endif
}

bool parse_image(const char* data, size_t size, const std::string& name, PnmImage& out, std::string& err) {
    const char* d = data ? data : "";
    switch (sniff_image(d, data ? size : 0)) {
        case ImageFormat::Png: return parse_png(d, size, name, out, err);
        case ImageFormat::Jpeg: return parse_jpeg(d, size, name, out, err);
        default: return parse_pnm(d, data ? size : 0, name, out, err);
    }
}

bool read_image(const std::string& path, PnmImage& out, std::string& err) {
    out = PnmImage();
    FileBytes f;
    if (!read_file(path, f, err)) return false;
    return parse_image(f.chars(), f.size(), path, out, err);
}

}  // namespace dffd_io

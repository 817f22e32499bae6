// libFuzzer target: the JPEG reader of `dffd texture --images` and `dffd render`'s texture maps
// (dffd_io::parse_jpeg, through libjpeg), through the image harness of fuzz_image.h.
//
// The reference is libjpeg itself driven plainly (jpeg_read_header, jpeg_start_decompress,
// scanlines; grey stays grey, everything else to RGB), the way its documentation shows, with
// none of the reader's code: a file it decodes with no warning is Valid and the reader must give
// the same samples; one it refuses with an error is Invalid and the reader must refuse it;
// Unsure when libjpeg only warns (corrupt data it would fill in, which the reader refuses by
// design), for CMYK/YCCK (refused by design) and for headers beyond the reader's documented
// limits (kPnmMaxSide a side, kPnmMaxPixels, and at most 1024 pixels per byte of file + 65536),
// whose rasters the reference does not allocate either.
// The generator encodes a valid JPEG with libjpeg's encoder (grey or RGB, 1 to 40 pixels a side,
// quality 20 to 100, baseline or progressive, optimised Huffman tables or not, restart markers
// or not): the reader must accept it and agree with the reference; the decoded samples must also
// be near the encoded ones (a mean error of at most 12 levels for the smooth pattern used at
// quality >= 75), so a reader that returned another image would be caught.
#include <csetjmp>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
// after <cstddef> and <cstdio>: jpeglib.h uses size_t and FILE without including them
#include <jpeglib.h>
#include <string>
#include <vector>

#include "dffd/io/image.h"
#include "fuzz_image.h"

namespace {

bool read(const char* data, size_t size, const std::string& name, fuzz::Decoded& out, std::string& err) {
    dffd_io::PnmImage img;
    if (!fuzz::decoded_from(dffd_io::parse_jpeg(data, size, name, img, err), img, out)) return false;
    return true;
}

// ---- the reference: plain libjpeg

struct RefErr {
    jpeg_error_mgr pub;
    jmp_buf jump;
    bool warned;
};

void ref_exit(j_common_ptr c) { longjmp(reinterpret_cast<RefErr*>(c->err)->jump, 1); }
void ref_message(j_common_ptr c, int level) {
    if (level < 0) reinterpret_cast<RefErr*>(c->err)->warned = true;
}

// 0: decoded; 1: error; 2: unsure (warnings, CMYK, beyond the limits). Plain data only here.
int ref_decode(const uint8_t* d, size_t n, uint32_t* w, uint32_t* h, int* ch, unsigned char** raster) {
    jpeg_decompress_struct ci;
    RefErr e;
    ci.err = jpeg_std_error(&e.pub);
    e.pub.error_exit = ref_exit;
    e.pub.emit_message = ref_message;
    e.warned = false;
    *raster = nullptr;
    jpeg_create_decompress(&ci);
    if (setjmp(e.jump)) {
        jpeg_destroy_decompress(&ci);
        std::free(*raster);
        *raster = nullptr;
        return 1;
    }
    jpeg_mem_src(&ci, d, (unsigned long)n);
    jpeg_read_header(&ci, TRUE);
    const uint64_t px = (uint64_t)ci.image_width * ci.image_height;
    if (ci.jpeg_color_space == JCS_CMYK || ci.jpeg_color_space == JCS_YCCK || ci.image_width > dffd_io::kPnmMaxSide ||
        ci.image_height > dffd_io::kPnmMaxSide || px > dffd_io::kPnmMaxPixels || px > 1024ull * n + 65536) {
        jpeg_destroy_decompress(&ci);
        return 2;
    }
    ci.out_color_space = ci.jpeg_color_space == JCS_GRAYSCALE ? JCS_GRAYSCALE : JCS_RGB;
    jpeg_start_decompress(&ci);
    *w = ci.output_width;
    *h = ci.output_height;
    *ch = ci.output_components;
    const size_t stride = (size_t)*w * (size_t)*ch;
    *raster = static_cast<unsigned char*>(std::malloc(stride * *h + 1));
    while (ci.output_scanline < ci.output_height) {
        JSAMPROW row = *raster + (size_t)ci.output_scanline * stride;
        jpeg_read_scanlines(&ci, &row, 1);
    }
    jpeg_finish_decompress(&ci);
    jpeg_destroy_decompress(&ci);
    return e.warned ? 2 : 0;
}

fuzz::Verdict reference(const uint8_t* d, size_t n, fuzz::Decoded& out) {
    if (n < 3 || d[0] != 0xFF || d[1] != 0xD8 || d[2] != 0xFF) return fuzz::Verdict::Invalid;
    uint32_t w = 0, h = 0;
    int ch = 0;
    unsigned char* raster = nullptr;
    const int r = ref_decode(d, n, &w, &h, &ch, &raster);
    if (r == 0) {
        out = fuzz::Decoded();
        out.width = w;
        out.height = h;
        out.channels = (uint32_t)ch;
        out.maxval = 255;
        out.samples.assign(raster, raster + (size_t)w * h * (size_t)ch);
    }
    std::free(raster);
    return r == 0 ? fuzz::Verdict::Valid : r == 1 ? fuzz::Verdict::Invalid : fuzz::Verdict::Unsure;
}

// ---- the generator: libjpeg's encoder

struct Sink {
    unsigned char* buf = nullptr;
    unsigned long size = 0;
};

bool encode(Sink* s, uint32_t w, uint32_t h, int ch, int quality, bool progressive, bool optimise, int restart,
            const unsigned char* pixels) {
    jpeg_compress_struct cc;
    RefErr e;
    cc.err = jpeg_std_error(&e.pub);
    e.pub.error_exit = ref_exit;
    e.pub.emit_message = ref_message;
    jpeg_create_compress(&cc);
    if (setjmp(e.jump)) {
        jpeg_destroy_compress(&cc);
        return false;
    }
    jpeg_mem_dest(&cc, &s->buf, &s->size);
    cc.image_width = w;
    cc.image_height = h;
    cc.input_components = ch;
    cc.in_color_space = ch == 1 ? JCS_GRAYSCALE : JCS_RGB;
    jpeg_set_defaults(&cc);
    jpeg_set_quality(&cc, quality, TRUE);
    cc.optimize_coding = optimise ? TRUE : FALSE;
    cc.restart_in_rows = restart;
    if (progressive) jpeg_simple_progression(&cc);
    jpeg_start_compress(&cc, TRUE);
    while (cc.next_scanline < h) {
        JSAMPROW row = const_cast<unsigned char*>(pixels) + (size_t)cc.next_scanline * w * (size_t)ch;
        jpeg_write_scanlines(&cc, &row, 1);
    }
    jpeg_finish_compress(&cc);
    jpeg_destroy_compress(&cc);
    return true;
}

void generate(fuzz::Choices& c, std::string& file, fuzz::Decoded& img) {
    const uint32_t w = 1 + c.below(40), h = 1 + c.below(40);
    const int ch = c.below(2) ? 3 : 1;
    const int quality = 20 + (int)c.below(81);
    std::vector<unsigned char> px((size_t)w * h * (size_t)ch);
    // A smooth ramp (no wrap-around: a sharp edge is what JPEG approximates worst): at most 60
    // levels across in x and in y, from 64 + base, channel k 10 k brighter (64..245).
    const uint32_t a = c.below(16), b = c.below(16), base = c.below(32);
    for (uint32_t y = 0; y < h; ++y)
        for (uint32_t x = 0; x < w; ++x)
            for (int k = 0; k < ch; ++k)
                px[((size_t)y * w + x) * (size_t)ch + (size_t)k] =
                    (unsigned char)(64 + base + a * 4 * x / w + b * 4 * y / h + 10 * (uint32_t)k);
    Sink s;
    if (!encode(&s, w, h, ch, quality, c.one_in(2), c.one_in(2), c.one_in(4) ? 1 : 0, px.data()))
        FUZZ_FAIL("libjpeg's encoder failed on a valid image");
    file.assign(reinterpret_cast<const char*>(s.buf), s.size);
    std::free(s.buf);
    FUZZ_CHECK(reference(reinterpret_cast<const uint8_t*>(file.data()), file.size(), img) == fuzz::Verdict::Valid);
    FUZZ_CHECK(img.width == w && img.height == h && img.channels == (uint32_t)ch);
    if (quality >= 75) {
        double err = 0;
        for (size_t i = 0; i < px.size(); ++i) err += std::abs((int)img.samples[i] - (int)px[i]);
        if (err / (double)px.size() > 12) {
            std::fprintf(stderr, "fuzz: mean error %.2f at quality %d (%ux%u, %d channels)\n", err / (double)px.size(),
                         quality, w, h, ch);
            FUZZ_FAIL("the decoded JPEG is far from the encoded image");
        }
    }
}

const fuzz::ImageReader kJpeg = {"JPEG", read, dffd_io::kPnmMaxSide, dffd_io::kPnmMaxPixels, reference, generate};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    return fuzz::run_image_target(kJpeg, data, size);
}

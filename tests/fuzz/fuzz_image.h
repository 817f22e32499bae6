// The harness the image-reader targets share (fuzz_pnm; a PNG or JPEG reader joins as one file,
// fuzz_<format>.cpp, that fills an ImageReader and calls run_image_target).
//
// Each input is read as it is, then checked:
//   - on failure: a message that starts with the file name, and nothing left in the output;
//   - on success: a size of 1 .. max_side a side and at most max_pixels, 1 to 4 channels, a
//     maxval of 1..65535, width x height x channels samples, none above maxval;
//   - against the format's reference decoder when the target has one (written in the target from
//     the format's specification, sharing no code with src/io): where it says the file is valid
//     the reader must accept it and give the same image, sample for sample (a refusal is a false
//     failure); where it says invalid the reader must refuse it; where it is unsure (what the
//     documentation leaves open) only the checks above apply.
// Then the input drives the target's generator of a valid file: the reader must accept it and
// give back exactly its image, and the reference, if any, must agree.
#ifndef DFFD_TESTS_FUZZ_IMAGE_H
#define DFFD_TESTS_FUZZ_IMAGE_H

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "fuzz_check.h"
#include "fuzz_gen.h"

namespace fuzz {

// An image as the targets compare them, whatever the reader's own type.
struct Decoded {
    uint32_t width = 0, height = 0, channels = 0, maxval = 0;
    std::vector<uint16_t> samples;  // rows top to bottom, channels interleaved
    bool empty() const { return width == 0 && height == 0 && channels == 0 && maxval == 0 && samples.empty(); }
    bool operator==(const Decoded& o) const {
        return width == o.width && height == o.height && channels == o.channels && maxval == o.maxval &&
               samples == o.samples;
    }
};

// A reader's image as the harness compares it; a failed read must have left the image empty (the
// readers' promise).
template <class Image>
bool decoded_from(bool ok, const Image& img, Decoded& out) {
    out = Decoded();
    if (!ok) {
        FUZZ_CHECK(img.width == 0 && img.height == 0 && img.channels == 0 && img.samples.empty());
        return false;
    }
    out.width = img.width;
    out.height = img.height;
    out.channels = img.channels;
    out.maxval = img.maxval;
    out.samples = img.samples;
    return true;
}

enum class Verdict { Valid, Invalid, Unsure };

struct ImageReader {
    const char* format;
    // The reader under test: bytes to an image; false with the message (out left empty).
    bool (*read)(const char* data, size_t size, const std::string& name, Decoded& out, std::string& err);
    uint32_t max_side;
    uint64_t max_pixels;
    // The reference decoder, or null.
    Verdict (*reference)(const uint8_t* data, size_t size, Decoded& out);
    // A valid file and its image from the choices, or null.
    void (*generate)(Choices& c, std::string& file, Decoded& image);
};

inline void check_image_result(const ImageReader& r, bool ok, const std::string& name, const Decoded& img,
                               const std::string& err) {
    if (!ok) {
        FUZZ_CHECK(err.size() > name.size() && err.compare(0, name.size(), name) == 0);
        FUZZ_CHECK(img.empty());
        return;
    }
    FUZZ_CHECK(img.width >= 1 && img.height >= 1 && img.width <= r.max_side && img.height <= r.max_side);
    FUZZ_CHECK(static_cast<uint64_t>(img.width) * img.height <= r.max_pixels);
    FUZZ_CHECK(img.channels >= 1 && img.channels <= 4);
    FUZZ_CHECK(img.maxval >= 1 && img.maxval <= 65535);
    FUZZ_CHECK(img.samples.size() == static_cast<size_t>(img.width) * img.height * img.channels);
    for (uint16_t s : img.samples) FUZZ_CHECK(s <= img.maxval);
}

inline void show_image_disagreement(const char* what, const std::string& err) {
    std::fprintf(stderr, "fuzz: %s%s%s\n", what, err.empty() ? "" : ": ", err.c_str());
}

inline int run_image_target(const ImageReader& r, const uint8_t* data, size_t size) {
    const std::string name = "fuzz";
    Decoded img;
    img.width = 7;  // stale content must be replaced
    std::string err = "stale";
    const bool ok = r.read(reinterpret_cast<const char*>(data), size, name, img, err);
    check_image_result(r, ok, name, img, err);
    if (r.reference) {
        Decoded want;
        const Verdict v = r.reference(data, size, want);
        if (v == Verdict::Valid && !ok) {
            show_image_disagreement("the reader refused a file the reference decodes", err);
            FUZZ_FAIL("false failure: a valid image refused");
        }
        if (v == Verdict::Invalid && ok) FUZZ_FAIL("the reader accepted a file the reference refuses");
        if (v == Verdict::Valid) FUZZ_CHECK(img == want);
    }
    if (r.generate) {
        Choices c(data, size);
        std::string file;
        Decoded want;
        r.generate(c, file, want);
        const Exact bytes(file);
        Decoded got;
        err.clear();
        if (!r.read(bytes.data(), bytes.size(), "generated", got, err)) {
            show_false_failure(file, err);
            FUZZ_FAIL("false failure: a valid generated image refused");
        }
        check_image_result(r, true, "generated", got, err);
        FUZZ_CHECK(got == want);
        if (r.reference) {
            Decoded ref;
            FUZZ_CHECK(r.reference(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), ref) == Verdict::Valid);
            FUZZ_CHECK(ref == want);
        }
    }
    return 0;
}

}  // namespace fuzz

#endif

// dffd_io images in: Netpbm (dffd/io/pnm.h), PNG through libpng and JPEG through libjpeg (the
// Debian libpng-dev and libjpeg-dev; a build without them reads PNM only and names the missing
// library for a PNG or JPEG file). For `dffd texture --images` and the texture maps of `dffd
// render`.
//
// The format is told by the content, not the name: a PNG signature, a JPEG start-of-image marker
// (FF D8 FF), else Netpbm. Every image comes out as a PnmImage: 1 channel (grey) or 3 (RGB),
// rows top to bottom, maxval 255 (8-bit samples) or 65535 (16-bit PNG samples).
//   - PNG: every colour type and bit depth; palettes and 1/2/4-bit grey expanded (tRNS ignored),
//     an alpha channel dropped (the colour samples as they are, not composited), interlaced
//     files deinterlaced; a bad CRC of a critical chunk, a truncated stream or a bad zlib stream
//     are errors.
//   - JPEG: baseline and progressive, grey or YCbCr (to RGB); CMYK/YCCK are refused; every
//     libjpeg warning (corrupt or truncated data, which libjpeg would fill in) is an error.
//   - Limits: kPnmMaxSide a side and kPnmMaxPixels, checked on the header before any raster is
//     allocated.
// Messages start with the file name: "tex.png: PNG: IHDR: CRC error", "tex.jpg: JPEG: Premature
// end of JPEG file", "tex.png: PNG input needs libpng (this build has none)".
#ifndef DFFD_IO_IMAGE_H
#define DFFD_IO_IMAGE_H

#include <cstddef>
#include <string>

#include "dffd/io/pnm.h"

namespace dffd_io {

enum class ImageFormat { Pnm, Png, Jpeg };

// The format by the first bytes (Pnm for anything that is neither PNG nor JPEG).
ImageFormat sniff_image(const char* data, size_t size);
// Whether this build reads the format.
bool image_format_available(ImageFormat f);

bool parse_png(const char* data, size_t size, const std::string& name, PnmImage& out, std::string& err);
bool parse_jpeg(const char* data, size_t size, const std::string& name, PnmImage& out, std::string& err);
// Any of the three, by content; out left empty on failure.
bool parse_image(const char* data, size_t size, const std::string& name, PnmImage& out, std::string& err);
bool read_image(const std::string& path, PnmImage& out, std::string& err);

}  // namespace dffd_io

#endif

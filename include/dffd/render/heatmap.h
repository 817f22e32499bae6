// dffd error heatmaps: the fixed colour scale of `dffd compare --colors` and `dffd render
// --error-to`, and the colour-bar legend drawn into a render (with its tick numbers in the
// renderer's own small bitmap font).
//
// The scale: a distance d maps to t = d / max, clipped to [0, 1], and t to the colour
// interpolated linearly (in 8-bit sRGB, rounded) between five control colours at t = 0, 1/4,
// 1/2, 3/4 and 1, chosen for a lightness that rises with t (dark blue, blue, green, yellow, pale
// yellow), so that the order reads on any display and in grey:
//     t = 0     ( 36,  52, 130)
//     t = 1/4   ( 30, 125, 170)
//     t = 1/2   ( 60, 180, 130)
//     t = 3/4   (190, 210,  70)
//     t = 1     (250, 235, 170)   and every distance above max
// A distance that is not a number gets magenta (255, 0, 255).
#ifndef DFFD_RENDER_HEATMAP_H
#define DFFD_RENDER_HEATMAP_H

#include <cstddef>
#include <cstdint>
#include <string>

#include "dffd/render/render.h"

namespace dffd_render {

// The colour of distance d on the scale of `max` (> 0).
void heat_colour(double d, double max, uint8_t rgb[3]);

// Draws text (digits, '.', '-', '+', 'e', ' ', 'x', '>', '<', '=' and lower-case a..z; other
// characters as a box) with its top-left corner at pixel (x, y), each glyph 5 x 7 font pixels
// of `scale` x `scale` image pixels and 1 font pixel apart; pixels outside the image are
// skipped. Returns the width drawn, in pixels.
uint32_t draw_text(Framebuffer& fb, int64_t x, int64_t y, const std::string& text, const uint8_t rgb[3],
                   uint32_t scale);
// The width text would take.
uint32_t text_width(const std::string& text, uint32_t scale);

// A vertical colour bar of the scale at the right of the image with `ticks` (>= 2) evenly spaced
// ticks from 0 to max, each labelled with its value (printf "%.3g"), the top one with a '+'
// (clipped above), and a caption above it. Sized from the image height (about 60% of it);
// nothing is drawn in an image under 64 x 64 pixels. Returns false when nothing was drawn.
bool draw_colour_bar(Framebuffer& fb, double max, uint32_t ticks, const std::string& caption);

}  // namespace dffd_render

#endif

// dffd error heatmaps (dffd/render/heatmap.h): the colour scale, a 5 x 7 bitmap font and the
// colour-bar legend.
#include "dffd/render/heatmap.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace dffd_render {

namespace {

// The scale's control colours at t = 0, 1/4, 1/2, 3/4, 1 (heatmap.h).
const uint8_t kControls[5][3] = {{36, 52, 130}, {30, 125, 170}, {60, 180, 130}, {190, 210, 70}, {250, 235, 170}};

// The font: each glyph 7 rows of 5 bits, the leftmost pixel the highest bit (0x10).
struct Glyph {
    char c;
    uint8_t rows[7];
};
const Glyph kGlyphs[] = {
    {' ', {0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00}},
    {'(', {0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02}},
    {')', {0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08}},
    {'+', {0x00, 0x04, 0x04, 0x1f, 0x04, 0x04, 0x00}},
    {'-', {0x00, 0x00, 0x00, 0x0e, 0x00, 0x00, 0x00}},
    {'.', {0x00, 0x00, 0x00, 0x00, 0x00, 0x0c, 0x0c}},
    {'0', {0x0e, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0e}},
    {'1', {0x04, 0x0c, 0x04, 0x04, 0x04, 0x04, 0x0e}},
    {'2', {0x0e, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1f}},
    {'3', {0x1e, 0x01, 0x01, 0x0e, 0x01, 0x01, 0x1e}},
    {'4', {0x02, 0x06, 0x0a, 0x12, 0x1f, 0x02, 0x02}},
    {'5', {0x1f, 0x10, 0x1e, 0x01, 0x01, 0x11, 0x0e}},
    {'6', {0x06, 0x08, 0x10, 0x1e, 0x11, 0x11, 0x0e}},
    {'7', {0x1f, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08}},
    {'8', {0x0e, 0x11, 0x11, 0x0e, 0x11, 0x11, 0x0e}},
    {'9', {0x0e, 0x11, 0x11, 0x0f, 0x01, 0x02, 0x0c}},
    {'<', {0x02, 0x04, 0x08, 0x10, 0x08, 0x04, 0x02}},
    {'=', {0x00, 0x00, 0x1f, 0x00, 0x1f, 0x00, 0x00}},
    {'>', {0x08, 0x04, 0x02, 0x01, 0x02, 0x04, 0x08}},
    {'a', {0x00, 0x00, 0x0e, 0x01, 0x0f, 0x11, 0x0f}},
    {'b', {0x10, 0x10, 0x1e, 0x11, 0x11, 0x11, 0x1e}},
    {'c', {0x00, 0x00, 0x0f, 0x10, 0x10, 0x10, 0x0f}},
    {'d', {0x01, 0x01, 0x0f, 0x11, 0x11, 0x11, 0x0f}},
    {'e', {0x00, 0x00, 0x0e, 0x11, 0x1f, 0x10, 0x0e}},
    {'f', {0x06, 0x08, 0x1e, 0x08, 0x08, 0x08, 0x08}},
    {'g', {0x00, 0x0f, 0x11, 0x11, 0x0f, 0x01, 0x0e}},
    {'h', {0x10, 0x10, 0x1e, 0x11, 0x11, 0x11, 0x11}},
    {'i', {0x04, 0x00, 0x0c, 0x04, 0x04, 0x04, 0x0e}},
    {'j', {0x02, 0x00, 0x06, 0x02, 0x02, 0x12, 0x0c}},
    {'k', {0x10, 0x10, 0x12, 0x14, 0x18, 0x14, 0x12}},
    {'l', {0x0c, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0e}},
    {'m', {0x00, 0x00, 0x1a, 0x15, 0x15, 0x15, 0x15}},
    {'n', {0x00, 0x00, 0x1e, 0x11, 0x11, 0x11, 0x11}},
    {'o', {0x00, 0x00, 0x0e, 0x11, 0x11, 0x11, 0x0e}},
    {'p', {0x00, 0x1e, 0x11, 0x11, 0x1e, 0x10, 0x10}},
    {'q', {0x00, 0x0f, 0x11, 0x11, 0x0f, 0x01, 0x01}},
    {'r', {0x00, 0x00, 0x16, 0x18, 0x10, 0x10, 0x10}},
    {'s', {0x00, 0x00, 0x0f, 0x10, 0x0e, 0x01, 0x1e}},
    {'t', {0x08, 0x08, 0x1e, 0x08, 0x08, 0x08, 0x06}},
    {'u', {0x00, 0x00, 0x11, 0x11, 0x11, 0x11, 0x0f}},
    {'v', {0x00, 0x00, 0x11, 0x11, 0x11, 0x0a, 0x04}},
    {'w', {0x00, 0x00, 0x11, 0x15, 0x15, 0x15, 0x0a}},
    {'x', {0x00, 0x00, 0x11, 0x0a, 0x04, 0x0a, 0x11}},
    {'y', {0x00, 0x11, 0x11, 0x11, 0x0f, 0x01, 0x0e}},
    {'z', {0x00, 0x00, 0x1f, 0x02, 0x04, 0x08, 0x1f}},

};
const uint8_t kBox[7] = {0x1f, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1f};

const uint8_t* glyph(char c) {
    for (const Glyph& g : kGlyphs)
        if (g.c == c) return g.rows;
    return kBox;
}

void put(Framebuffer& fb, int64_t x, int64_t y, const uint8_t rgb[3]) {
    if (x < 0 || y < 0 || x >= (int64_t)fb.width || y >= (int64_t)fb.height) return;
    uint8_t* p = fb.rgb.data() + 3 * ((size_t)y * fb.width + (size_t)x);
    for (int k = 0; k < 3; ++k) p[k] = rgb[k];
}

void fill(Framebuffer& fb, int64_t x0, int64_t y0, int64_t x1, int64_t y1, const uint8_t rgb[3]) {
    for (int64_t y = y0; y < y1; ++y)
        for (int64_t x = x0; x < x1; ++x) put(fb, x, y, rgb);
}

}  // namespace

void heat_colour(double d, double max, uint8_t rgb[3]) {
    if (std::isnan(d) || !(max > 0)) {
        rgb[0] = 255;
        rgb[1] = 0;
        rgb[2] = 255;
        return;
    }
    double t = d / max;
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    const double s = t * 4.0;
    int i = (int)std::floor(s);
    if (i > 3) i = 3;
    const double f = s - i;
    for (int k = 0; k < 3; ++k)
        rgb[k] = (uint8_t)std::lround((1.0 - f) * kControls[i][k] + f * kControls[i + 1][k]);
}

uint32_t text_width(const std::string& text, uint32_t scale) {
    return text.empty() ? 0 : (uint32_t)(6 * text.size() - 1) * scale;
}

uint32_t draw_text(Framebuffer& fb, int64_t x, int64_t y, const std::string& text, const uint8_t rgb[3],
                   uint32_t scale) {
    if (fb.rgb.empty() || scale == 0) return 0;
    int64_t cx = x;
    for (char c : text) {
        const uint8_t* rows = glyph(c);
        for (int r = 0; r < 7; ++r)
            for (int b = 0; b < 5; ++b)
                if (rows[r] & (0x10 >> b))
                    fill(fb, cx + b * (int64_t)scale, y + r * (int64_t)scale, cx + (b + 1) * (int64_t)scale,
                         y + (r + 1) * (int64_t)scale, rgb);
        cx += 6 * (int64_t)scale;
    }
    return text_width(text, scale);
}

bool draw_colour_bar(Framebuffer& fb, double max, uint32_t ticks, const std::string& caption) {
    if (fb.rgb.empty() || fb.width < 64 || fb.height < 64 || !(max > 0) || ticks < 2) return false;
    static const uint8_t kInk[3] = {235, 235, 235};
    const uint32_t scale = fb.height >= 480 ? 2 : 1;
    const int64_t bar_h = (int64_t)(0.6 * fb.height), bar_w = std::max<int64_t>(8, fb.width / 40);
    char buf[32];
    uint32_t label_w = 0;
    for (uint32_t i = 0; i < ticks; ++i) {
        std::snprintf(buf, sizeof buf, "%.3g%s", max * i / (ticks - 1), i + 1 == ticks ? "+" : "");
        label_w = std::max(label_w, text_width(buf, scale));
    }
    const int64_t margin = 8 * (int64_t)scale;
    const int64_t x0 = (int64_t)fb.width - margin - (int64_t)label_w - 4 * (int64_t)scale - bar_w;
    const int64_t y0 = ((int64_t)fb.height - bar_h) / 2, y1 = y0 + bar_h;
    // The bar: the top row is t = 1, the bottom t = 0, framed.
    for (int64_t y = y0; y < y1; ++y) {
        uint8_t c[3];
        heat_colour((double)(y1 - 1 - y) / (double)(bar_h - 1), 1.0, c);
        fill(fb, x0, y, x0 + bar_w, y + 1, c);
    }
    fill(fb, x0 - 1, y0 - 1, x0 + bar_w + 1, y0, kInk);
    fill(fb, x0 - 1, y1, x0 + bar_w + 1, y1 + 1, kInk);
    fill(fb, x0 - 1, y0, x0, y1, kInk);
    fill(fb, x0 + bar_w, y0, x0 + bar_w + 1, y1, kInk);
    // Ticks and their numbers.
    for (uint32_t i = 0; i < ticks; ++i) {
        const int64_t y = y1 - 1 - (int64_t)std::llround((double)i * (double)(bar_h - 1) / (double)(ticks - 1));
        fill(fb, x0 + bar_w, y, x0 + bar_w + 3 * (int64_t)scale, y + 1, kInk);
        std::snprintf(buf, sizeof buf, "%.3g%s", max * i / (ticks - 1), i + 1 == ticks ? "+" : "");
        draw_text(fb, x0 + bar_w + 4 * (int64_t)scale, y - 3 * (int64_t)scale, buf, kInk, scale);
    }
    if (!caption.empty()) {
        const int64_t w = text_width(caption, scale);
        int64_t cx = x0 + bar_w / 2 - w / 2;
        if (cx + w > (int64_t)fb.width - 2) cx = (int64_t)fb.width - 2 - w;
        draw_text(fb, cx, y0 - 14 * (int64_t)scale, caption, kInk, scale);
    }
    return true;
}

}  // namespace dffd_render

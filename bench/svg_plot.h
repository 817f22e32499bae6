// A small SVG line-plot writer for the benchmark reports: linear or log axes, error bars, a legend. Standard library
// only, no exceptions, and the same input always gives the same bytes, so plots can be diffed and committed.
#ifndef DFFD_BENCH_SVG_PLOT_H
#define DFFD_BENCH_SVG_PLOT_H

#include <string>
#include <vector>

namespace bench {

struct Series {
    std::string name;          // legend entry; a series without a name is drawn but left out of the legend
    std::vector<double> x, y;  // paired by index (extra values in the longer one are ignored); a point with a
                               // non-finite value, |value| > 1e300, or a non-positive value on a log axis is
                               // skipped and breaks the line
    std::vector<double> y_lo, y_hi;  // optional: empty, or one per point; a vertical bar min..max at each point
                                     // (a bar with an unusable end is not drawn, its point still is)
    bool dashed = false;
    bool markers = true;  // a small marker per point; the shape cycles circle, square, triangle, diamond
};

struct Plot {
    std::string title, x_label, y_label;  // labels carry units, e.g. "observations", "time (ms)"
    bool log_x = false, log_y = false;
    std::vector<Series> series;  // colours cycle through the 8 of the Okabe-Ito palette
    std::string note;            // optional one line of small text under the plot (machine, commit, ...)
    int width = 640, height = 420;  // pixels, clamped to 200..8192 x 150..8192
};

// The whole SVG document (UTF-8). Text is escaped and invalid UTF-8 or control characters become '?' or spaces,
// so the result is always well-formed XML; with no usable point at all it is the frame saying "no data". Returns
// an empty string only if memory runs out.
std::string svg_plot(const Plot& p);

// Writes svg_plot(p) to path + ".tmp" and renames it onto path, so readers never see half a file. On failure
// returns false, leaves no temporary behind and sets err to the file concerned and what went wrong.
bool write_svg_plot(const Plot& p, const std::string& path, std::string& err);

}  // namespace bench

#endif

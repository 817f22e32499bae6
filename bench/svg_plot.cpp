// SVG line plots for the benchmark reports (see svg_plot.h).
#include "svg_plot.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <utility>

namespace bench {
namespace {

// Okabe & Ito's colour-blind-safe palette, reordered so that yellow, the weakest on white, comes last.
const char* const kColours[] = {"#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#F0E442"};
const double kCharWidth = 6.6;  // rough advance of an 11 px sans-serif glyph; sizes margins and the legend only

struct Tick {
    double t;           // position in axis space (log10 of the value on a log axis)
    std::string label;  // empty: tick mark and gridline only
    bool major;
};

struct Axis {
    bool log;
    double lo = 0, hi = 1;  // axis space
    double p0 = 0, p1 = 1;  // pixels of lo and hi
    std::vector<Tick> ticks;
    explicit Axis(bool log_axis) : log(log_axis) {}
    double px(double t) const { return p0 + (t - lo) / (hi - lo) * (p1 - p0); }
};

// snprintf in the C locale writes '.', but a program that calls setlocale must still not get "1,5" in its SVG.
std::string fmt(const char* format, int precision, double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, format, precision, v + 0.0);  // + 0.0 turns -0 into 0
    std::string s = buf;
    std::replace(s.begin(), s.end(), ',', '.');
    return s;
}

// Pixel coordinates: 0.01 px is far below what shows; rounding first keeps "-0" out of small negatives too.
std::string coord(double v) {
    std::string s = fmt("%.*f", 2, std::round(v * 100) / 100);
    while (s.back() == '0') s.pop_back();
    if (s.back() == '.') s.pop_back();
    return s;
}

// "%.*g" with the exponent shortened: 1e+06 -> 1e6, 2.5e-07 -> 2.5e-7.
std::string sig_label(double v, int digits) {
    const std::string s = fmt("%.*g", digits, v);
    const size_t e = s.find('e');
    if (e == std::string::npos || e + 2 >= s.size()) return s;
    size_t i = e + 2;  // past the exponent's sign, which %g always writes
    while (i + 1 < s.size() && s[i] == '0') ++i;
    return s.substr(0, e + 1) + (s[e + 1] == '-' ? "-" : "") + s.substr(i);
}

// Length of the UTF-8 sequence at s[i] if it encodes a character XML 1.0 allows, else 0.
size_t xml_char_len(const std::string& s, size_t i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x80) return c >= 0x20 ? 1 : 0;
    const size_t n = c >= 0xF8 ? 0 : c >= 0xF0 ? 4 : c >= 0xE0 ? 3 : c >= 0xC0 ? 2 : 0;
    if (n == 0 || i + n > s.size()) return 0;
    uint32_t cp = c & (0x7Fu >> n);
    for (size_t k = 1; k < n; ++k) {
        const auto d = static_cast<unsigned char>(s[i + k]);
        if ((d & 0xC0) != 0x80) return 0;
        cp = cp << 6 | (d & 0x3Fu);
    }
    const uint32_t shortest[] = {0, 0, 0x80, 0x800, 0x10000};  // overlong encodings are invalid UTF-8
    const bool ok = cp >= shortest[n] && cp <= 0x10FFFF && !(cp >= 0xD800 && cp <= 0xDFFF) && cp != 0xFFFE &&
                    cp != 0xFFFF;
    return ok ? n : 0;
}

// Escaped text; control characters (a newline in a one-line note) become spaces, broken UTF-8 becomes '?'.
std::string esc(const std::string& s) {
    std::string out;
    for (size_t i = 0; i < s.size();) {
        const size_t n = xml_char_len(s, i);
        const char c = s[i];
        if (n == 0) out += static_cast<unsigned char>(c) < 0x20 ? ' ' : '?';
        else if (c == '&') out += "&amp;";
        else if (c == '<') out += "&lt;";
        else if (c == '>') out += "&gt;";
        else if (c == '"') out += "&quot;";
        else out.append(s, i, n);
        i += n ? n : 1;
    }
    return out;
}

size_t glyphs(const std::string& s) {  // code points, for width estimates
    return static_cast<size_t>(std::count_if(s.begin(), s.end(), [](char c) { return (c & 0xC0) != 0x80; }));
}

// Multiples inside [lo, hi] of a step 1, 2 or 5 x 10^k, choosing the step whose count is nearest 6 within 4..8. Such
// steps cannot always put 4..8 ticks inside (1.7 units: 0.2 gives 9, 0.5 gives 3); then the coarser step is taken
// and the range widened at the end nearer to its next multiple.
std::vector<Tick> nice_ticks(double& lo, double& hi) {
    const double base = std::pow(10.0, std::floor(std::log10(hi - lo)) - 1);
    const double mult[] = {1, 2, 5, 10, 20, 50, 100};
    const auto first = [&](double step) { return std::ceil(lo / step - 1e-9); };  // tolerates k * step / step > k
    const auto last = [&](double step) { return std::floor(hi / step + 1e-9); };
    size_t pick = 0;
    double best = 0, count = 0;
    for (size_t i = 0; i < 7; ++i) {
        const double n = last(base * mult[i]) - first(base * mult[i]) + 1;
        const double score = std::fabs(n - 6) + (n < 4 || n > 8 ? 100 : 0);
        if (i == 0 || score < best) best = score, pick = i, count = n;
    }
    if (count > 8 && pick < 6) ++pick;
    const double step = base * mult[pick];
    if (last(step) - first(step) + 1 < 4) {
        const double down = lo - std::floor(lo / step) * step, up = std::ceil(hi / step) * step - hi;
        if (down > 0 && (up == 0 || down <= up)) lo = std::floor(lo / step) * step;
        else hi = std::ceil(hi / step) * step;
    }
    // Enough digits to tell neighbouring ticks apart; plain decimals while they stay short.
    const int k = static_cast<int>(std::floor(std::log10(step) + 1e-9));
    const double biggest = std::max(std::fabs(lo), std::fabs(hi));
    const bool plain = biggest < 1e5 && k >= -4;
    const int digits = std::clamp(static_cast<int>(std::floor(std::log10(biggest) + 1e-9)) - k + 1, 1, 15);
    std::vector<Tick> ticks;
    for (double i = first(step); i <= last(step) && ticks.size() < 50; i += 1)
        ticks.push_back({i * step, plain ? fmt("%.*f", std::max(0, -k), i * step) : sig_label(i * step, digits), true});
    return ticks;
}

// m x 10^k as a plain number from 0.001 to 900000, as "2e6" outside.
std::string log_label(int m, int k) {
    if (k < -3 || k > 5) return std::to_string(m) + "e" + std::to_string(k);
    return fmt("%.*f", std::max(0, -k), m * std::pow(10.0, k));
}

// Decades (every n-th one if there are more than 8). Under three decades also 2..9 x 10^k, labelled (first 2 and 5,
// then all) until at least three ticks carry a label; a range too narrow even for that (say 100..130) gets linear
// ticks on the values instead.
std::vector<Tick> log_ticks(double& lo, double& hi) {
    std::vector<Tick> ticks;
    if (hi - lo >= 3) {
        const double stride = std::ceil((std::floor(hi) - std::ceil(lo) + 1) / 8);
        for (double k = std::ceil(lo); k <= hi; k += 1)
            if (std::fmod(k, stride) == 0) ticks.push_back({k, log_label(1, static_cast<int>(k)), true});
        return ticks;
    }
    for (int level = 0; level < 3; ++level) {
        ticks.clear();
        int labelled = 0;
        for (double k = std::floor(lo); k <= hi; k += 1)
            for (int m = 1; m <= 9; ++m) {
                const double t = k + std::log10(static_cast<double>(m));
                if (t < lo || t > hi) continue;
                const bool show = m == 1 || level == 2 || (level == 1 && (m == 2 || m == 5));
                labelled += show;
                ticks.push_back({t, show ? log_label(m, static_cast<int>(k)) : std::string(), m == 1});
            }
        if (labelled >= 3) return ticks;
    }
    double value_lo = std::pow(10.0, lo), value_hi = std::pow(10.0, hi);  // so narrow that value_lo > 0 stays
    ticks = nice_ticks(value_lo, value_hi);
    lo = std::log10(value_lo), hi = std::log10(value_hi);
    for (Tick& t : ticks) t.t = std::log10(t.t);
    return ticks;
}

// Pads the data range [lo, hi] (axis space) by 5% a side, a degenerate one (one value) by a fixed amount: 10% of
// the value, or on a log axis a little over a factor of 2, so that v/2 and 2v are ticks, then ticks.
void set_range(Axis& a, double lo, double hi) {
    const double span = hi - lo, mag = std::max(std::fabs(lo), std::fabs(hi));
    const double pad = span > 1e-9 * mag ? 0.05 * span : a.log ? 0.31 : mag > 0 ? 0.1 * mag : 1;
    a.lo = lo - pad;
    a.hi = hi + pad;
    a.ticks = a.log ? log_ticks(a.lo, a.hi) : nice_ticks(a.lo, a.hi);
}

// Which tick labels to draw: majors first, then the others wherever they do not overlap one already placed.
std::vector<size_t> placed_labels(const Axis& a, bool horizontal) {
    std::vector<size_t> keep;
    std::vector<std::pair<double, double>> taken;
    for (int pass = 0; pass < 2; ++pass)
        for (size_t i = 0; i < a.ticks.size(); ++i) {
            const Tick& t = a.ticks[i];
            if (t.label.empty() || t.major != (pass == 0)) continue;
            const double c = a.px(t.t);
            const double half = horizontal ? 0.5 * kCharWidth * static_cast<double>(glyphs(t.label)) + 3 : 7;
            bool clash = false;
            for (const auto& s : taken) clash = clash || (c - half < s.second && c + half > s.first);
            if (!clash) taken.push_back({c - half, c + half}), keep.push_back(i);
        }
    return keep;
}

std::string marker(size_t shape, double x, double y) {
    const std::string cx = coord(x), cy = coord(y);
    switch (shape % 4) {
    case 0: return "<circle cx=\"" + cx + "\" cy=\"" + cy + "\" r=\"3\"/>";
    case 1: return "<rect x=\"" + coord(x - 3) + "\" y=\"" + coord(y - 3) + "\" width=\"6\" height=\"6\"/>";
    case 2: return "<path d=\"M" + cx + "," + coord(y - 3.8) + "l3.5,6.3h-7z\"/>";
    default: return "<path d=\"M" + cx + "," + coord(y - 4) + "l4,4l-4,4l-4,-4z\"/>";
    }
}

std::string text(double x, double y, const std::string& attrs, const std::string& s) {
    return "<text x=\"" + coord(x) + "\" y=\"" + coord(y) + "\"" + attrs + ">" + esc(s) + "</text>\n";
}

bool usable(double v, bool log) { return std::isfinite(v) && std::fabs(v) <= 1e300 && (!log || v > 0); }

std::string render(const Plot& p) {
    const int W = std::clamp(p.width, 200, 8192), H = std::clamp(p.height, 150, 8192);
    Axis ax(p.log_x), ay(p.log_y);

    // Usable points per series in axis space; a NaN x marks a gap, where the line breaks.
    struct Point {
        double x, y, lo, hi;
        bool bar;
    };
    const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
    double xlo = inf, xhi = -inf, ylo = inf, yhi = -inf;
    std::vector<std::vector<Point>> points(p.series.size());
    for (size_t i = 0; i < p.series.size(); ++i) {
        const Series& s = p.series[i];
        const size_t n = std::min(s.x.size(), s.y.size());
        const bool bars = s.y_lo.size() >= n && s.y_hi.size() >= n;
        for (size_t j = 0; j < n; ++j) {
            if (!usable(s.x[j], ax.log) || !usable(s.y[j], ay.log)) {
                points[i].push_back({nan, nan, nan, nan, false});
                continue;
            }
            Point q{s.x[j], s.y[j], s.y[j], s.y[j], false};
            if (bars && usable(s.y_lo[j], ay.log) && usable(s.y_hi[j], ay.log))
                q.lo = std::min(s.y_lo[j], s.y_hi[j]), q.hi = std::max(s.y_lo[j], s.y_hi[j]), q.bar = true;
            if (ax.log) q.x = std::log10(q.x);
            if (ay.log) q.y = std::log10(q.y), q.lo = std::log10(q.lo), q.hi = std::log10(q.hi);
            xlo = std::min(xlo, q.x), xhi = std::max(xhi, q.x);
            ylo = std::min({ylo, q.y, q.lo}), yhi = std::max({yhi, q.y, q.hi});
            points[i].push_back(q);
        }
    }
    const bool have_data = xlo <= xhi;
    if (have_data) set_range(ax, xlo, xhi), set_range(ay, ylo, yhi);

    // Margins from what goes in them: the left one fits the widest y label, capped at a third of the width.
    size_t ychars = 0;
    for (const Tick& t : ay.ticks) ychars = std::max(ychars, glyphs(t.label));
    const double left = std::min(W / 3.0, (p.y_label.empty() ? 12 : 30) + kCharWidth * static_cast<double>(ychars) + 8);
    const double top = p.title.empty() ? 14 : 36, bottom = H - 44 - (p.note.empty() ? 0 : 16), right = W - 24;
    ax.p0 = left, ax.p1 = right, ay.p0 = bottom, ay.p1 = top;

    const std::string size = "width=\"" + std::to_string(W) + "\" height=\"" + std::to_string(H) + "\" viewBox=\"0 0 " +
                             std::to_string(W) + " " + std::to_string(H) + "\"";
    std::string out = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" " + size +
                      " font-family=\"sans-serif\" font-size=\"11\">\n";
    out += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
    if (!p.title.empty())
        out += text(W / 2.0, 22, " text-anchor=\"middle\" font-size=\"14\" font-weight=\"bold\"", p.title);

    // Gridlines (unlabelled minor ones fainter) under everything, then tick marks pointing out of the frame, labels.
    std::string grid[2], marks, labels;
    const std::string L = coord(left), R = coord(right), T = coord(top), B = coord(bottom);
    for (const Tick& t : ax.ticks) {
        const std::string x = coord(ax.px(t.t));
        grid[t.major || !t.label.empty()] += "M" + x + "," + T + "V" + B;
        marks += "M" + x + "," + B + "v" + (t.major ? "5" : "3");
    }
    for (const Tick& t : ay.ticks) {
        const std::string y = coord(ay.px(t.t));
        grid[t.major || !t.label.empty()] += "M" + L + "," + y + "H" + R;
        marks += "M" + L + "," + y + "h" + (t.major ? "-5" : "-3");
    }
    for (size_t i : placed_labels(ax, true))
        labels += text(ax.px(ax.ticks[i].t), bottom + 17, " text-anchor=\"middle\"", ax.ticks[i].label);
    for (size_t i : placed_labels(ay, false))
        labels += text(left - 7, ay.px(ay.ticks[i].t) + 4, " text-anchor=\"end\"", ay.ticks[i].label);
    if (!grid[0].empty()) out += "<path d=\"" + grid[0] + "\" stroke=\"#f0f0f0\"/>\n";
    if (!grid[1].empty()) out += "<path d=\"" + grid[1] + "\" stroke=\"#dcdcdc\"/>\n";
    out += "<rect x=\"" + L + "\" y=\"" + T + "\" width=\"" + coord(right - left) + "\" height=\"" +
           coord(bottom - top) + "\" fill=\"none\" stroke=\"#333\"/>\n";
    if (!marks.empty()) out += "<path d=\"" + marks + "\" stroke=\"#333\"/>\n";
    out += labels;
    const std::string middle = " text-anchor=\"middle\"";
    if (!p.x_label.empty()) out += text((left + right) / 2, bottom + 36, middle + " font-size=\"12\"", p.x_label);
    if (!p.y_label.empty())
        out += "<text transform=\"translate(15," + coord((top + bottom) / 2) +
               ") rotate(-90)\" text-anchor=\"middle\" font-size=\"12\">" + esc(p.y_label) + "</text>\n";
    if (!have_data)
        out += text((left + right) / 2, (top + bottom) / 2, middle + " font-size=\"14\" fill=\"#777\"", "no data");

    // Series: error bars, then the line, then markers on top. Points, and samples every ~8 px along the lines, are
    // kept to place the legend.
    std::vector<std::pair<double, double>> occupied;
    for (size_t i = 0; have_data && i < p.series.size(); ++i) {
        const Series& s = p.series[i];
        std::string line, bars, dots;
        bool pen_down = false;
        for (const Point& q : points[i]) {
            if (std::isnan(q.x)) {
                pen_down = false;
                continue;
            }
            const double x = ax.px(q.x), y = ay.px(q.y);
            if (pen_down) {
                const auto [x_prev, y_prev] = occupied.back();
                const double steps = std::min(500.0, std::ceil(std::hypot(x - x_prev, y - y_prev) / 8));
                for (double k = 1; k < steps; k += 1)
                    occupied.push_back({x_prev + (x - x_prev) * k / steps, y_prev + (y - y_prev) * k / steps});
            }
            line += (pen_down ? "L" : "M") + coord(x) + "," + coord(y);
            pen_down = true;
            if (q.bar) {
                const std::string a = coord(ay.px(q.lo)), b = coord(ay.px(q.hi)), x0 = coord(x - 3);
                bars += "M" + coord(x) + "," + a + "V" + b + "M" + x0 + "," + a + "h6M" + x0 + "," + b + "h6";
            }
            if (s.markers) dots += marker(i, x, y);
            occupied.push_back({x, y});
        }
        const std::string colour = kColours[i % 8];
        out += "<g stroke=\"" + colour + "\" fill=\"" + colour + "\">\n";
        if (!bars.empty()) out += "<path d=\"" + bars + "\" fill=\"none\"/>\n";
        if (line.find('L') != std::string::npos)
            out += "<path d=\"" + line + "\" fill=\"none\" stroke-width=\"1.6\"" +
                   (s.dashed ? " stroke-dasharray=\"6 4\"" : "") + "/>\n";
        if (!dots.empty()) out += "<g stroke=\"none\">" + dots + "</g>\n";
        out += "</g>\n";
    }

    // Legend in the corner of the plot area covering the fewest points (ties: top left, top right, bottom left, ...).
    std::vector<size_t> named;
    size_t chars = 0;
    for (size_t i = 0; have_data && i < p.series.size(); ++i)
        if (!p.series[i].name.empty()) named.push_back(i), chars = std::max(chars, glyphs(p.series[i].name));
    if (!named.empty()) {
        const double w = 44 + kCharWidth * static_cast<double>(chars), h = 8 + 16.0 * static_cast<double>(named.size());
        const double cx[] = {left + 8, right - 8 - w, left + 8, right - 8 - w};
        const double cy[] = {top + 8, top + 8, bottom - 8 - h, bottom - 8 - h};
        size_t corner = 0, fewest = SIZE_MAX;
        for (size_t c = 0; c < 4; ++c) {
            const size_t n = static_cast<size_t>(std::count_if(occupied.begin(), occupied.end(), [&](const auto& q) {
                return q.first > cx[c] - 4 && q.first < cx[c] + w + 4 && q.second > cy[c] - 4 &&
                       q.second < cy[c] + h + 4;
            }));
            if (n < fewest) fewest = n, corner = c;
        }
        const double bx = cx[corner], by = cy[corner];
        out += "<rect x=\"" + coord(bx) + "\" y=\"" + coord(by) + "\" width=\"" + coord(w) + "\" height=\"" + coord(h) +
               "\" fill=\"white\" fill-opacity=\"0.9\" stroke=\"#999\"/>\n";
        for (size_t r = 0; r < named.size(); ++r) {
            const Series& s = p.series[named[r]];
            const std::string colour = kColours[named[r] % 8];
            const double y = by + 12 + 16.0 * static_cast<double>(r);
            out += "<g stroke=\"" + colour + "\" fill=\"" + colour + "\"><path d=\"M" + coord(bx + 6) + "," + coord(y) +
                   "h26\" stroke-width=\"1.6\"" + (s.dashed ? " stroke-dasharray=\"6 4\"" : "") + "/>";
            if (s.markers) out += "<g stroke=\"none\">" + marker(named[r], bx + 19, y) + "</g>";
            out += "</g>\n" + text(bx + 38, y + 4, "", s.name);
        }
    }
    if (!p.note.empty()) out += text(8, H - 6, " font-size=\"10\" fill=\"#555\"", p.note);
    return out + "</svg>\n";
}

}  // namespace

std::string svg_plot(const Plot& p) {
    try {
        return render(p);
    } catch (...) {  // only std::bad_alloc can get here; the header promises no exceptions
        return std::string();
    }
}

bool write_svg_plot(const Plot& p, const std::string& path, std::string& err) {
    try {
        const auto fail = [&](const std::string& what, int e) {
            err = what + ": " + std::strerror(e ? e : EIO);
            return false;
        };
        if (path.empty()) return fail("svg plot: empty output path", EINVAL);
        const std::string doc = render(p), tmp = path + ".tmp";
        FILE* f = std::fopen(tmp.c_str(), "wb");
        int e = errno;  // read before building a message, which may allocate and so touch errno
        if (!f) return fail(tmp + ": cannot open for writing", e);
        bool ok = std::fwrite(doc.data(), 1, doc.size(), f) == doc.size();
        e = ok ? 0 : errno;
        if (std::fclose(f) != 0 && ok) ok = false, e = errno;  // fclose flushes: a full disk often shows only here
        if (ok && std::rename(tmp.c_str(), path.c_str()) == 0) return true;
        if (ok) e = errno;
        std::remove(tmp.c_str());
        return fail(ok ? "cannot rename " + tmp + " to " + path : tmp + ": write failed", e);
    } catch (...) {  // std::bad_alloc; no path that made the temporary file allocates before removing it
        try {
            err = "out of memory";
        } catch (...) {
        }
        return false;
    }
}

}  // namespace bench

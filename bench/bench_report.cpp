// The benchmark report: reads the CSVs that bench/run_bench.sh leaves in a results directory and
// writes, beside them, one SVG plot per figure (bench/svg_plot.h), memory.csv (the arena's
// high-water mark of every case, with the bytes per vertex, observation and control point) and
// summary.md (the headline ratios, the growth exponents, the memory and accuracy tables, the
// plots). A missing CSV or peer leaves its rows out and says so; nothing here times anything.
//
//   bench_report DIR
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "bench_common.h"
#include "svg_plot.h"

namespace {

struct Table {
    bool loaded = false;
    std::string name, machine;  // machine: the "# machine=..." line, without "# "
    std::vector<std::string> cols;
    std::vector<std::vector<std::string>> rows;

    int col(const char* c) const {
        for (size_t i = 0; i < cols.size(); ++i)
            if (cols[i] == c) return (int)i;
        return -1;
    }
    std::string str(size_t r, const char* c) const {
        const int i = col(c);
        return i >= 0 && (size_t)i < rows[r].size() ? rows[r][(size_t)i] : std::string();
    }
    double num(size_t r, const char* c) const {
        const std::string s = str(r, c);
        if (s.empty()) return std::nan("");
        char* end = nullptr;
        const double v = std::strtod(s.c_str(), &end);
        return end && *end == '\0' ? v : std::nan("");
    }
};

std::vector<std::string> split_csv(const std::string& line) {
    std::vector<std::string> out(1);
    for (char ch : line) {
        if (ch == ',') out.emplace_back();
        else if (ch != '\r' && ch != '\n') out.back() += ch;
    }
    return out;
}

// The first k functions of one case of profile.txt (bench/profile.sh: '## case', then
// 'share,function' and one 'NN.NN%,name' line each): "name NN.NN%, ...", empty when missing.
std::string profile_top(const std::string& dir, const std::string& which, int k) {
    FILE* f = std::fopen((dir + "/profile.txt").c_str(), "r");
    if (!f) return std::string();
    std::string out;
    bool in = false;
    int got = 0;
    char buf[1024];
    while (std::fgets(buf, sizeof buf, f)) {
        std::string line(buf);
        while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
        if (line.rfind("## ", 0) == 0) {
            in = line.substr(3) == which;
            continue;
        }
        const size_t comma = line.find(',');
        if (!in || comma == std::string::npos || comma == 0 || line[comma - 1] != '%' || got >= k) continue;
        out += (got ? ", " : "") + line.substr(comma + 1) + " " + line.substr(0, comma);
        ++got;
    }
    std::fclose(f);
    return out;
}

Table load(const std::string& dir, const std::string& name) {
    Table t;
    t.name = name;
    FILE* f = std::fopen((dir + "/" + name + ".csv").c_str(), "r");
    if (!f) return t;
    std::string line;
    int ch;
    auto flush = [&]() {
        if (line.empty()) return;
        if (line[0] == '#') {
            if (t.machine.empty() && line.compare(0, 10, "# machine=") == 0) t.machine = line.substr(2);
        } else if (t.cols.empty()) {
            t.cols = split_csv(line);
        } else {
            t.rows.push_back(split_csv(line));
        }
        line.clear();
    };
    while ((ch = std::fgetc(f)) != EOF) {
        if (ch == '\n') flush();
        else line += (char)ch;
    }
    flush();
    std::fclose(f);
    t.loaded = !t.cols.empty();
    return t;
}

std::string fmt(const char* f, double v) {
    if (!std::isfinite(v)) return "-";
    char b[64];
    std::snprintf(b, sizeof b, f, v);
    return b;
}

// "12.3 (11.9-13.0)": a median with its min and max.
std::string spread(double med, double lo, double hi, const char* f) {
    if (!std::isfinite(med)) return "-";
    std::string s = fmt(f, med);
    if (std::isfinite(lo) && std::isfinite(hi)) s += " (" + fmt(f, lo) + "-" + fmt(f, hi) + ")";
    return s;
}

std::string bytes_str(double b) {
    if (!std::isfinite(b)) return "-";
    if (b >= 1024.0 * 1024.0 * 1024.0) return fmt("%.2f GiB", b / (1024.0 * 1024.0 * 1024.0));
    if (b >= 1024.0 * 1024.0) return fmt("%.2f MiB", b / (1024.0 * 1024.0));
    if (b >= 1024.0) return fmt("%.1f KiB", b / 1024.0);
    return fmt("%.0f B", b);
}

// Rows of t where every (column, value) pair matches.
std::vector<size_t> select(const Table& t, const std::vector<std::pair<const char*, std::string>>& where) {
    std::vector<size_t> out;
    for (size_t r = 0; r < t.rows.size(); ++r) {
        bool ok = true;
        for (const auto& w : where) ok = ok && t.str(r, w.first) == w.second;
        if (ok) out.push_back(r);
    }
    return out;
}

// A series of column y against column x over the rows, with lo/hi columns as error bars if given.
bench::Series series(const Table& t, const std::vector<size_t>& rows, const char* x, const char* y, const char* lo,
                     const char* hi, const std::string& name, double scale = 1.0) {
    bench::Series s;
    s.name = name;
    for (size_t r : rows) {
        s.x.push_back(t.num(r, x));
        s.y.push_back(scale * t.num(r, y));
        if (lo && hi) {
            s.y_lo.push_back(scale * t.num(r, lo));
            s.y_hi.push_back(scale * t.num(r, hi));
        }
    }
    return s;
}

// "machine, N CPUs, commit C, date D" from the header line (the plots' note: the flags are long).
std::string short_machine(const std::string& h) {
    auto field = [&](const char* key) {
        const size_t k = h.find(key);
        if (k == std::string::npos) return std::string();
        const size_t a = k + std::strlen(key), b = h.find(';', a);
        return h.substr(a, b == std::string::npos ? std::string::npos : b - a);
    };
    return field("machine=") + ", " + field("cpus=") + " CPUs, " + field("compiler=") + ", commit " +
           field("commit=") + ", " + field("date=");
}

struct Report {
    std::string dir;
    std::string md;
    std::vector<std::string> written, skipped;
    std::string machine;
    int failures = 0;

    void plot(const bench::Plot& p, const std::string& file) {
        bool any = false;
        for (const bench::Series& s : p.series) any = any || !s.x.empty();
        if (!any) {
            skipped.push_back(file + " (no rows)");
            return;
        }
        bench::Plot q = p;
        if (q.note.empty()) q.note = short_machine(machine);
        std::string err;
        if (!bench::write_svg_plot(q, dir + "/" + file, err)) {
            std::fprintf(stderr, "bench_report: %s\n", err.c_str());
            ++failures;
            return;
        }
        written.push_back(file);
        md += "![" + p.title + "](" + file + ")\n\n";
    }
};

// Growth exponent of y against x, as text with its range ("1.02 over 1e3-1e6").
std::string exponent(const bench::Series& s) {
    const double e = bench::loglog_slope(s.x, s.y);
    if (!std::isfinite(e)) return "-";
    double lo = 0, hi = 0;
    bool first = true;
    for (size_t i = 0; i < s.x.size(); ++i) {
        if (!(s.x[i] > 0.0) || !(s.y[i] > 0.0)) continue;
        lo = first || s.x[i] < lo ? s.x[i] : lo;
        hi = first || s.x[i] > hi ? s.x[i] : hi;
        first = false;
    }
    return fmt("%.2f", e) + " (" + fmt("%.0f", lo) + " to " + fmt("%.0f", hi) + ")";
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: %s RESULTS_DIR\n", argv[0]);
        return 2;
    }
    Report rep;
    rep.dir = argv[1];
    const Table freeze = load(rep.dir, "freeze"), fig6a = load(rep.dir, "fig6a"), fig6b = load(rep.dir, "fig6b"),
                fmodel = load(rep.dir, "scaling_freeze_model"), fctrl = load(rep.dir, "scaling_freeze_controls"),
                fitctrl = load(rep.dir, "scaling_fit_controls"), delaunay = load(rep.dir, "delaunay"),
                acc = load(rep.dir, "accuracy_controls");
    const Table* all[] = {&freeze, &fig6a, &fig6b, &fmodel, &fctrl, &fitctrl, &delaunay, &acc};
    std::vector<std::string> missing;
    for (const Table* t : all) {
        if (!t->loaded) missing.push_back(t->name + ".csv");
        else if (rep.machine.empty()) rep.machine = t->machine;
    }
    std::string& md = rep.md;
    md += "# dffd benchmark summary\n\n";
    md += "Written by `bench_report` from the CSVs in this directory (`tools/run.sh bench`). Machine and build: `" +
          rep.machine + "`. Timings are the median of repeated runs, min and max in brackets; ours and the peer's";
    md += " runs are interleaved in the same process, so the ratios hold on a noisy machine.\n\n";
    if (!missing.empty()) {
        md += "Missing (not run): ";
        for (size_t i = 0; i < missing.size(); ++i) md += (i ? ", " : "") + missing[i];
        md += ".\n\n";
    }

    // ---- headline ratios ------------------------------------------------------------------
    md += "## Headline ratios\n\n| case | dffd | peer | ratio |\n|---|---|---|---|\n";
    for (size_t r : select(freeze, {{"impl", "dffd"}})) {
        const std::string c = freeze.str(r, "controls");
        const std::vector<size_t> p = select(freeze, {{"impl", "cgal"}, {"controls", c}});
        md += "| freeze, head " + freeze.str(r, "vertices") + " vertices, " + c + " controls | " +
              spread(freeze.num(r, "median_ms"), freeze.num(r, "min_ms"), freeze.num(r, "max_ms"), "%.2f") + " ms | ";
        md += p.empty() ? std::string("CGAL not run | - |\n")
                        : "CGAL " + spread(freeze.num(p[0], "median_ms"), freeze.num(p[0], "min_ms"),
                                           freeze.num(p[0], "max_ms"), "%.1f") +
                              " ms | **" + fmt("%.1fx", freeze.num(r, "speedup_vs_cgal")) + "** |\n";
        md += "| freeze, same, against the paper (65 s, 300 MHz R12000) | " + fmt("%.2f", freeze.num(r, "median_ms")) +
              " ms | 65 s | " + fmt("%.0fx", freeze.num(r, "speedup_vs_paper")) + " |\n";
    }
    for (const char* threads : {"1", "2"})
        for (size_t r : select(fig6b, {{"impl", "dffd"}, {"threads", threads}})) {
            const std::string n = fig6b.str(r, "observations");
            if (n != "1000" && n != "10000" && n != "100000") continue;
            const std::vector<size_t> p = select(fig6b, {{"impl", "ceres"}, {"threads", threads}, {"observations", n}});
            md += "| fit (Fig. 6(b)), " + n + " observations, 3 iterations, " + threads +
                  (threads[0] == '1' ? " thread | " : " threads | ") +
                  spread(fig6b.num(r, "median_ms"), fig6b.num(r, "min_ms"), fig6b.num(r, "max_ms"), "%.1f") + " ms | ";
            md += p.empty() ? std::string("Ceres not run | - |\n")
                            : "Ceres " + spread(fig6b.num(p[0], "median_ms"), fig6b.num(p[0], "min_ms"),
                                                fig6b.num(p[0], "max_ms"), "%.0f") +
                                  " ms | **" + fmt("%.1fx", fig6b.num(r, "speedup_vs_ceres")) + "** (costs differ by " +
                                  fig6b.str(r, "cost_rel_diff") + ") |\n";
        }
    // The Python module against the C API's one call (bench/bench_python.py; optional: only when
    // the module was built).
    const Table pyo = load(rep.dir, "python_overhead");
    for (size_t r : select(pyo, {{"impl", "python"}})) {
        const std::string cfg = pyo.str(r, "config");
        const std::vector<size_t> c = select(pyo, {{"impl", "c"}, {"config", cfg}});
        if (c.empty()) continue;
        md += "| fit through Python (`dffd.fit`), " + pyo.str(r, "observations") + " observations, " +
              (cfg == "paper" ? std::string("the paper's setting") : std::string("dffd fit's defaults")) +
              ", 1 thread | " +
              spread(pyo.num(r, "median_ms"), pyo.num(r, "min_ms"), pyo.num(r, "max_ms"), "%.1f") + " ms | C API (`dffd_fit_simple`) " +
              spread(pyo.num(c[0], "median_ms"), pyo.num(c[0], "min_ms"), pyo.num(c[0], "max_ms"), "%.1f") +
              " ms | overhead **" + fmt("%+.1f%%", 100 * pyo.num(r, "overhead_vs_c")) + "** (minima " +
              fmt("%+.1f%%", 100 * pyo.num(r, "overhead_min_vs_c")) + ") |\n";
    }
    for (size_t r : select(delaunay, {{"impl", "dffd"}})) {
        const std::string n = delaunay.str(r, "n");
        if (n != "1000000" && n != "10000") continue;
        const std::string d = delaunay.str(r, "distribution");
        const std::vector<size_t> p = select(delaunay, {{"impl", "cgal"}, {"distribution", d}, {"n", n}});
        md += "| Delaunay, " + n + " points, " + d + " | " +
              spread(1e3 * delaunay.num(r, "median_s"), 1e3 * delaunay.num(r, "min_s"), 1e3 * delaunay.num(r, "max_s"),
                     "%.1f") +
              " ms | ";
        md += p.empty() ? std::string("CGAL not run | - |\n")
                        : "CGAL " + fmt("%.1f", 1e3 * delaunay.num(p[0], "median_s")) + " ms | **" +
                              fmt("%.2fx", delaunay.num(r, "throughput_ratio_vs_cgal")) + "** |\n";
    }
    // closest.csv's comparison lines with Embree (bench_closest_embree): '# embree_vs_dffd,N,key=value,...'.
    struct EmbreeRow {
        std::string n, ours, hinted, theirs, ratio, ratio_h, worst;
    };
    std::vector<EmbreeRow> embree;
    bool closest_loaded = false;
    // The fit scene's closest-point passes (bench_closest's '# fit_floor' line): with the fit's
    // hints, with each pass's own answers as hints (all 4 passes, and the first 3).
    double floor_hinted_ms = std::nan(""), floor_exact_ms = std::nan(""), floor_exact3_ms = std::nan("");
    if (FILE* f = std::fopen((rep.dir + "/closest.csv").c_str(), "r")) {
        closest_loaded = true;
        char buf[1024];
        while (std::fgets(buf, sizeof buf, f)) {
            const std::string line(buf);
            if (line.rfind("# fit_floor,", 0) == 0) {
                // '# fit_floor,N,passes=4,hinted_ms=..,exact_hints_ms=..,passes3_exact_hints_ms=.. (...)'
                for (const std::string& part : split_csv(line.substr(2))) {
                    const size_t eq = part.find('=');
                    if (eq == std::string::npos) continue;
                    const std::string k = part.substr(0, eq);
                    const double v = std::atof(part.c_str() + eq + 1);
                    if (k == "hinted_ms") floor_hinted_ms = v;
                    else if (k == "exact_hints_ms") floor_exact_ms = v;
                    else if (k == "passes3_exact_hints_ms") floor_exact3_ms = v;
                }
                continue;
            }
            if (line.rfind("# embree_vs_dffd,", 0) != 0) continue;
            const std::vector<std::string> parts = split_csv(line.substr(2));
            EmbreeRow e;
            for (size_t i = 1; i < parts.size(); ++i) {
                const size_t eq = parts[i].find('=');
                const std::string k = eq == std::string::npos ? "" : parts[i].substr(0, eq);
                std::string v = eq == std::string::npos ? parts[i] : parts[i].substr(eq + 1);
                while (!v.empty() && (v.back() == '\n' || v.back() == '\r')) v.pop_back();
                if (i == 1) e.n = v;
                else if (k == "dffd_ns") e.ours = v;
                else if (k == "dffd_hinted_ns") e.hinted = v;
                else if (k == "embree_ns") e.theirs = v;
                else if (k == "ratio") e.ratio = v;
                else if (k == "ratio_hinted") e.ratio_h = v;
                else if (k == "embree_max_disagreement") e.worst = v;
            }
            if (e.n == "10000" || e.n == "100000") embree.push_back(e);
        }
        std::fclose(f);
    }
    for (const EmbreeRow& e : embree)
        md += "| closest point on the head, " + e.n + " noisy queries, 1 thread: unhinted / hinted by the previous "
              "answers (exact, double) | " + e.ours + " / " + e.hinted + " ns a query | Embree " + e.theirs +
              " ns (float; distances off by up to " + e.worst + " of the diagonal) | **" + e.ratio + "x / " +
              e.ratio_h + "x** |\n";
    if (closest_loaded && embree.empty()) md += "| closest point, against Embree | | Embree not run | - |\n";
    md += "\n";

    // ---- the performance goals: one row a goal, from the same CSVs ----------------------------
    {
        const Table many = load(rep.dir, "many_controls"), many4 = load(rep.dir, "many_controls_10000");
        md += "## Performance goals\n\nOne row a goal, each figure from the CSVs of this directory. *met*: the goal "
              "holds at the median.\n\n| goal | dffd | peer | ratio | met |\n|---|---|---|---|---|\n";
        auto yes = [](bool ok) { return std::string(ok ? "yes" : "no"); };
        for (const char* threads : {"1", "2"}) {
            const std::vector<size_t> r =
                select(fig6b, {{"impl", "dffd"}, {"threads", threads}, {"observations", "10000"}});
            if (r.empty()) continue;
            const std::vector<size_t> p =
                select(fig6b, {{"impl", "ceres"}, {"threads", threads}, {"observations", "10000"}});
            const double ms = fig6b.num(r[0], "median_ms"), goal = threads[0] == '1' ? 12.0 : 8.0;
            md += "| fit, 10^4 observations, 3 iterations, head, " + fig6b.str(r[0], "controls") + " controls, " +
                  threads + (threads[0] == '1' ? " thread" : " threads") + ": <= " + fmt("%.0f", goal) + " ms | " +
                  fmt("%.1f", ms) + " ms (attach " + fmt("%.1f", fig6b.num(r[0], "attach_ms")) + ", assemble " +
                  fmt("%.1f", fig6b.num(r[0], "assemble_ms")) + ", LM " + fmt("%.1f", fig6b.num(r[0], "lm_ms")) +
                  ") | " +
                  (p.empty() ? std::string("Ceres not run | - | ")
                             : "Ceres " + fmt("%.0f", fig6b.num(p[0], "median_ms")) + " ms | " +
                                   fmt("%.1fx", fig6b.num(r[0], "speedup_vs_ceres")) + " | ") +
                  yes(ms <= goal) + " |\n";
        }
        for (const EmbreeRow& e : embree)
            md += "| closest point, head, " + e.n + " noisy queries, 1 thread: >= 3x Embree a query | " + e.ours +
                  " ns (hinted " + e.hinted + " ns) | Embree " + e.theirs + " ns | " + e.ratio + "x (hinted " +
                  e.ratio_h + "x) | " + yes(std::atof(e.ratio.c_str()) >= 3.0) + " |\n";
        // delaunay_thp.csv: the same at 10^6 with transparent huge pages for both sides.
        const Table thp = load(rep.dir, "delaunay_thp");
        for (const Table* t : {&delaunay, &thp})
            for (const char* d : {"uniform", "clustered", "sphere"})
                for (size_t r : select(*t, {{"impl", "dffd"}, {"distribution", d}, {"n", "1000000"}})) {
                    const std::vector<size_t> p =
                        select(*t, {{"impl", "cgal"}, {"distribution", d}, {"n", "1000000"}});
                    const double ratio = t->num(r, "throughput_ratio_vs_cgal");
                    const double bpp = t->num(r, "arena_bytes_per_point");
                    md += std::string("| Delaunay, 10^6 points, ") + d + ", 1 thread" +
                          (t == &thp ? ", transparent huge pages for both" : "") + ": >= 3x CGAL, <= 300 B/point | " +
                          fmt("%.0f", 1e3 * t->num(r, "median_s")) + " ms, " + fmt("%.0f", bpp) + " B/point | " +
                          (p.empty() ? std::string("CGAL not run | - | -")
                                     : "CGAL " + fmt("%.0f", 1e3 * t->num(p[0], "median_s")) + " ms | " +
                                           fmt("%.2fx", ratio) + " | " + yes(ratio >= 3.0 && bpp <= 300.0)) +
                          " |\n";
                }
        for (size_t r : select(freeze, {{"impl", "dffd"}})) {
            const std::vector<size_t> p = select(freeze, {{"impl", "cgal"}, {"controls", freeze.str(r, "controls")}});
            const double ratio = freeze.num(r, "speedup_vs_cgal");
            md += "| freeze, head, " + freeze.str(r, "controls") + " controls: >= 12x CGAL | " +
                  fmt("%.2f", freeze.num(r, "median_ms")) + " ms | " +
                  (p.empty() ? std::string("CGAL not run | - | -")
                             : "CGAL " + fmt("%.1f", freeze.num(p[0], "median_ms")) + " ms | " + fmt("%.1fx", ratio) +
                                   " | " + yes(ratio >= 12.0)) +
                  " |\n";
        }
        for (const char* threads : {"1", "2"})
            for (size_t r : select(fitctrl, {{"impl", "dffd"}, {"threads", threads}})) {
                if (fitctrl.num(r, "controls") < 900) continue;
                const double ms = fitctrl.num(r, "median_ms");
                md += "| fit, 10^4 observations, head, " + fitctrl.str(r, "controls") + " controls, " + threads +
                      (threads[0] == '1' ? " thread" : " threads") + ": <= 150 ms | " + fmt("%.0f", ms) + " ms (LM " +
                      fmt("%.0f", fitctrl.num(r, "lm_ms")) + "), arena " + bytes_str(fitctrl.num(r, "arena_bytes")) +
                      " | - | - | " + yes(ms <= 150.0) + " |\n";
            }
        for (const Table* t : {&many, &many4})
            for (size_t r : select(*t, {{"impl", "dffd"}, {"threads", "1"}})) {
                const double m = t->num(r, "controls") - 8, arena = t->num(r, "arena_bytes");
                const double whole = 144.0 * m * (m + 1) / 2;  // the two matrices over the whole lower triangle
                md += "| fit, 10^4 observations, the head split 1-to-4 twice, " + t->str(r, "controls") +
                      " controls, 1 thread: runs here, memory with the envelope | " +
                      fmt("%.2f", 1e-3 * t->num(r, "median_ms")) + " s (LM " + fmt("%.2f", 1e-3 * t->num(r, "lm_ms")) +
                      " s), arena " + bytes_str(arena) + " | the two matrices over the whole triangle: " +
                      bytes_str(whole) + " | " + fmt("%.2f", arena / whole) + " of it | " +
                      yes(std::isfinite(arena) && arena < whole) + " |\n";
            }
        md += "\n";
    }

    // ---- what bounds the goals not met ----------------------------------------------------
    {
        const Table closest = load(rep.dir, "closest");
        md += "## What bounds the goals not met\n\n"
              "The floors below are measured, not estimated: the same searches given the answer (each query's "
              "own closest triangle as its hint) do only the proof that nothing is closer, the least work of "
              "this exact search on this hierarchy. Where each one's time goes, by function: `profile.txt` "
              "(`tools/run.sh profile`).\n\n| goal | floor or cause | what it shows |\n|---|---|---|\n";
        for (const char* threads : {"1", "2"}) {
            const std::vector<size_t> r =
                select(fig6b, {{"impl", "dffd"}, {"threads", threads}, {"observations", "10000"}});
            if (r.empty() || !std::isfinite(floor_exact_ms)) continue;
            const bool one = threads[0] == '1';
            const double goal = one ? 12.0 : 8.0, div = one ? 1.0 : 2.0;
            const double rest = fig6b.num(r[0], "assemble_ms") + fig6b.num(r[0], "lm_ms");
            const double with_final = floor_exact_ms / div + rest, without = floor_exact3_ms / div + rest;
            md += "| fit, 10^4 observations, " + std::string(threads) + (one ? " thread" : " threads") + ": <= " +
                  fmt("%.0f", goal) + " ms | the 4 closest-point passes of the fit's scene with exact hints: " +
                  fmt("%.1f", floor_exact_ms) + " ms on 1 thread (with the fit's hints " + fmt("%.1f", floor_hinted_ms) +
                  "; the first 3 alone " + fmt("%.1f", floor_exact3_ms) + ")" +
                  (one ? std::string() : std::string(", halved for 2 cores (at best)")) + ", plus this row's assembly and LM (" +
                  fmt("%.1f", rest) + " ms): " + fmt("%.1f", with_final) + " ms, " + fmt("%.1f", without) +
                  " ms without the final figures | " +
                  (std::min(with_final, without) > goal
                       ? std::string("out of reach with this hierarchy and assembly, even with the answers known")
                       : std::string("within reach: the hints and the rest of the pass cost the difference")) +
                  " |\n";
        }
        for (const char* n : {"10000", "100000"}) {
            const std::vector<size_t> ex = select(closest, {{"impl", "dffd"}, {"points", n}, {"hint", "exact"}});
            const std::vector<size_t> em = select(closest, {{"impl", "embree"}, {"points", n}});
            if (ex.empty() || em.empty()) continue;
            const double ours = closest.num(ex[0], "ns_per_query"), theirs = closest.num(em[0], "ns_per_query");
            md += "| closest point, " + std::string(n) + " noisy queries: >= 3x Embree | with exact hints " +
                  fmt("%.0f", ours) + " ns a query (" + fmt("%.1f", closest.num(ex[0], "nodes_per_query")) +
                  " nodes, " + fmt("%.2f", closest.num(ex[0], "triangles_per_query")) + " triangles); 3x Embree is " +
                  fmt("%.0f", theirs / 3.0) + " ns | the best ratio this search can reach: " +
                  fmt("%.2fx", theirs / ours) + " |\n";
        }
        for (const char* d : {"uniform", "clustered", "sphere"}) {
            const std::vector<size_t> big = select(delaunay, {{"impl", "dffd"}, {"distribution", d}, {"n", "1000000"}});
            const std::vector<size_t> peer = select(delaunay, {{"impl", "cgal"}, {"distribution", d}, {"n", "1000000"}});
            const std::vector<size_t> small = select(delaunay, {{"impl", "dffd"}, {"distribution", d}, {"n", "30000"}});
            if (big.empty() || peer.empty() || small.empty()) continue;
            const double target = 3.0 * delaunay.num(peer[0], "points_per_s");
            md += std::string("| Delaunay, 10^6 points, ") + d + ": >= 3x CGAL | 3x CGAL is " +
                  fmt("%.0f", 1e-3 * target) + "k points/s; dffd " + fmt("%.0f", 1e-3 * delaunay.num(big[0], "points_per_s")) +
                  "k at 10^6, " + fmt("%.0f", 1e-3 * delaunay.num(small[0], "points_per_s")) +
                  "k at 30000 points (an arena of " +
                  fmt("%.0f", 30000 * delaunay.num(small[0], "arena_bytes_per_point") / 1048576.0) +
                  " MiB); per point " +
                  fmt("%.1f", delaunay.num(big[0], "cavity_mean")) + " cavity tetrahedra, " +
                  fmt("%.1f", delaunay.num(big[0], "walk_steps_per_point")) + " walk steps | " +
                  (delaunay.num(small[0], "points_per_s") < target
                       ? std::string("the per-point work exceeds the goal even with a small arena; no bound "
                                     "shown: HXT reaches it elsewhere")
                       : std::string("memory traffic is the gap")) +
                  " |\n";
        }
        const std::string fr = profile_top(rep.dir, "freeze_68", 3), dl = profile_top(rep.dir, "delaunay_uniform", 4);
        if (!dl.empty()) md += "| Delaunay, by function (profile.txt, uniform points up to 10^6) | " + dl + " | |\n";
        md += "| freeze, head: >= 12x CGAL | no floor measured; by function (profile.txt, 68 controls): " +
              (fr.empty() ? std::string("profile.txt missing") : fr) +
              " | no bound shown (dffd_sibson_query holds the Sibson volumes, inlined) |\n\n";
    }

    // ---- Fig. 6(a) --------------------------------------------------------------------------
    md += "## Fig. 6(a): convergence against lambda\n\n";
    if (fig6a.loaded) {
        bench::Plot pm, pv;
        pm.title = "Fig. 6(a): median data-to-model distance";
        pm.x_label = "outer iteration";
        pm.y_label = "median distance / L";
        pv.title = "RMS vertex error to the truth";
        pv.x_label = "outer iteration";
        pv.y_label = "vertex RMS / L";
        std::map<double, std::vector<size_t>> by;
        for (size_t r = 0; r < fig6a.rows.size(); ++r) by[fig6a.num(r, "lambda")].push_back(r);
        md += "| lambda | median distance / L | vertex RMS / L |\n|---|---|---|\n";
        for (const auto& kv : by) {
            const std::string name = "lambda " + fmt("%g", kv.first);
            pm.series.push_back(series(fig6a, kv.second, "iteration", "median_over_L", nullptr, nullptr, name));
            pv.series.push_back(series(fig6a, kv.second, "iteration", "vertex_rms_over_L", nullptr, nullptr, name));
            std::string a, b;
            for (size_t r : kv.second) {
                const std::string it = fig6a.str(r, "iteration");
                if (it != "0" && it != "3" && r != kv.second.back()) continue;
                a += (a.empty() ? "" : ", ") + fmt("%.4f", fig6a.num(r, "median_over_L"));
                b += (b.empty() ? "" : ", ") + fmt("%.4f", fig6a.num(r, "vertex_rms_over_L"));
            }
            md += "| " + fmt("%g", kv.first) + " | " + a + " | " + b + " |\n";
        }
        // The spread over lambda after the last iteration, of both measures (relative to their smallest).
        double mlo = INFINITY, mhi = -INFINITY, vlo = INFINITY, vhi = -INFINITY;
        for (const auto& kv : by) {
            const size_t r = kv.second.back();
            mlo = std::min(mlo, fig6a.num(r, "median_over_L"));
            mhi = std::max(mhi, fig6a.num(r, "median_over_L"));
            vlo = std::min(vlo, fig6a.num(r, "vertex_rms_over_L"));
            vhi = std::max(vhi, fig6a.num(r, "vertex_rms_over_L"));
        }
        md += "\nL is the model's bounding-box diagonal; the columns are the start, the third and the last iteration. "
              "After the last iteration the median distance spans " + fmt("%.4f", mlo) + " to " + fmt("%.4f", mhi) +
              " (" + fmt("%.0f%%", 100.0 * (mhi - mlo) / mlo) + ") over the lambdas, the vertex error " +
              fmt("%.4f", vlo) + " to " + fmt("%.4f", vhi) + " (" + fmt("%.0f%%", 100.0 * (vhi - vlo) / vlo) + ").\n\n";
        rep.plot(pm, "fig6a_median.svg");
        rep.plot(pv, "fig6a_vertex_error.svg");
    }

    // ---- Fig. 6(b) --------------------------------------------------------------------------
    md += "## Fig. 6(b): fit time against the number of observations\n\n";
    if (fig6b.loaded) {
        bench::Plot p;
        p.title = "Fig. 6(b): fit time, 3 iterations, lambda 1";
        p.x_label = "observations";
        p.y_label = "time (ms)";
        p.log_x = p.log_y = true;
        for (const char* impl : {"dffd", "ceres"})
            for (const char* th : {"1", "2"}) {
                const std::vector<size_t> rows = select(fig6b, {{"impl", impl}, {"threads", th}});
                if (rows.empty()) continue;
                bench::Series s = series(fig6b, rows, "observations", "median_ms", "min_ms", "max_ms",
                                         std::string(impl) + ", " + th + (th[0] == '1' ? " thread" : " threads"));
                s.dashed = th[0] != '1';
                md += "- " + s.name + ": growth exponent " + exponent(s) + "\n";
                p.series.push_back(s);
            }
        md += "\n";
        rep.plot(p, "fig6b.svg");
    }

    // ---- scaling ----------------------------------------------------------------------------
    md +=
        "## Scaling\n\nGrowth exponents: the least-squares slope of log(time) against log(size) over the range "
        "shown.\n\n"
        "| curve | dffd | peer |\n|---|---|---|\n";
    std::string plots_md;
    std::swap(plots_md, md);  // the plots go after the table
    auto scaling = [&](const Table& t, const char* x, const char* xlabel, const char* title, const char* file,
                       const char* what, const std::vector<std::pair<const char*, std::string>>& extra,
                       const char* peer_name) {
        if (!t.loaded) return std::string();
        bench::Plot p;
        p.title = title;
        p.x_label = xlabel;
        p.y_label = "time (ms)";
        p.log_x = p.log_y = true;
        std::vector<std::pair<const char*, std::string>> w = extra;
        w.push_back({"impl", "dffd"});
        bench::Series ours = series(t, select(t, w), x, "median_ms", "min_ms", "max_ms", "dffd");
        w.back().second = peer_name;
        bench::Series peer = series(t, select(t, w), x, "median_ms", "min_ms", "max_ms", peer_name);
        peer.dashed = true;
        p.series.push_back(ours);
        if (!peer.x.empty()) p.series.push_back(peer);
        rep.plot(p, file);
        return std::string("| ") + what + " | " + exponent(ours) + " | " +
               (peer.x.empty() ? std::string("-") : std::string(peer_name) + " " + exponent(peer)) + " |\n";
    };
    std::string table;
    table += scaling(fmodel, "vertices", "model vertices", "Freeze time against the model's size (60 controls)",
                     "scaling_freeze_model.svg", "freeze against model vertices", {}, "cgal");
    table += scaling(fctrl, "controls", "control points", "Freeze time against the number of control points (head)",
                     "scaling_freeze_controls.svg", "freeze against control points", {}, "cgal");
    if (fitctrl.loaded) {
        bench::Plot p;
        p.title = "Fit time against the number of control points (10^4 observations)";
        p.x_label = "control points";
        p.y_label = "time (ms)";
        p.log_x = p.log_y = true;
        for (const char* th : {"1", "2"}) {
            const std::vector<size_t> rows = select(fitctrl, {{"impl", "dffd"}, {"threads", th}});
            if (rows.empty()) continue;
            bench::Series s = series(fitctrl, rows, "controls", "median_ms", "min_ms", "max_ms",
                                     std::string("dffd, ") + th + (th[0] == '1' ? " thread" : " threads"));
            s.dashed = th[0] != '1';
            table += "| fit against control points, " + std::string(th) + (th[0] == '1' ? " thread" : " threads") +
                     " | " + exponent(s) + " | - |\n";
            p.series.push_back(s);
        }
        rep.plot(p, "scaling_fit_controls.svg");
    }
    if (delaunay.loaded) {
        bench::Plot p;
        p.title = "Delaunay build time against the number of points";
        p.x_label = "points";
        p.y_label = "time (ms)";
        p.log_x = p.log_y = true;
        for (const char* d : {"uniform", "clustered", "sphere"}) {
            std::string ex[2];
            for (int k = 0; k < 2; ++k) {
                const char* impl = k ? "cgal" : "dffd";
                const std::vector<size_t> rows = select(delaunay, {{"impl", impl}, {"distribution", d}});
                if (rows.empty()) continue;
                bench::Series s = series(delaunay, rows, "n", "median_s", "min_s", "max_s",
                                         std::string(impl) + ", " + d, 1e3);
                s.dashed = k == 1;
                ex[k] = exponent(s);
                p.series.push_back(s);
            }
            if (!ex[0].empty())
                table += "| Delaunay build, " + std::string(d) + " | " + ex[0] + " | " +
                         (ex[1].empty() ? std::string("-") : "cgal " + ex[1]) + " |\n";
        }
        rep.plot(p, "scaling_delaunay.svg");
    }
    std::swap(plots_md, md);
    md += table + "\n" + plots_md;

    // ---- accuracy against the number of control points ------------------------------------
    md += "## Accuracy against the number of control points\n\n";
    if (acc.loaded) {
        bench::Plot p;
        p.title = "RMS vertex error to the truth against the control points (lambda 1)";
        p.x_label = "control points";
        p.y_label = "vertex RMS / L";
        p.log_x = true;
        md += "| controls | vertex RMS / L: start | after 3 iterations | after 10 | median distance / L after 10 |\n"
              "|---|---|---|---|---|\n";
        int last_it = 0;
        for (size_t r = 0; r < acc.rows.size(); ++r) last_it = std::max(last_it, atoi(acc.str(r, "iteration").c_str()));
        for (const std::string& it : {std::string("3"), std::to_string(last_it)}) {
            bench::Series s = series(acc, select(acc, {{"iteration", it}}), "controls", "vertex_rms_over_L", nullptr,
                                     nullptr, "after " + it + " iterations");
            s.dashed = it != "3";
            p.series.push_back(s);
        }
        for (size_t r : select(acc, {{"iteration", "0"}})) {
            const std::string c = acc.str(r, "controls");
            const std::vector<size_t> r3 = select(acc, {{"controls", c}, {"iteration", "3"}});
            const std::vector<size_t> rl = select(acc, {{"controls", c}, {"iteration", std::to_string(last_it)}});
            md += "| " + c + " | " + fmt("%.4f", acc.num(r, "vertex_rms_over_L")) + " | " +
                  (r3.empty() ? "-" : fmt("%.4f", acc.num(r3[0], "vertex_rms_over_L"))) + " | " +
                  (rl.empty() ? "-" : fmt("%.4f", acc.num(rl[0], "vertex_rms_over_L"))) + " | " +
                  (rl.empty() ? "-" : fmt("%.4f", acc.num(rl[0], "median_over_L"))) + " |\n";
        }
        md += "\n";
        rep.plot(p, "accuracy_controls.svg");
    }

    // ---- the accuracy suite (bench_suite: accuracy_<shape>.csv) -----------------------------
    {
        static const char* kShapes[] = {"warp", "bumps", "head_man", "lion_head", "devil", "nefertiti"};
        std::vector<Table> suite;
        for (const char* shp : kShapes) {
            Table t = load(rep.dir, std::string("accuracy_") + shp);
            if (t.loaded) suite.push_back(t);
        }
        md += "## Accuracy suite: held-out shapes\n\n";
        if (suite.empty()) {
            md += "Not run (bench_suite).\n\n";
        } else {
            md += "The generic head (1487 vertices, a 60-vertex control mesh) fitted to scans of shapes it was not "
                  "made from (`bench_suite`, one CSV per shape): two smooth warps of itself that no coarse DFFD "
                  "reproduces, and other real heads (a man's, a lion's, a horned mannequin's; a face mask), each "
                  "sampled with noise 0.005 L, 20% outliers and the back missing ('clean': no noise, no outliers). "
                  "Mean and 95th percentile of the symmetric surface distance over the region the data cover, in "
                  "thousandths of L (the start's bounding-box diagonal); inv: inverted model triangles; time: the "
                  "whole fit, freeze(s) included, one thread. **paper**: lambda 1, weights exp, 3 iterations, one "
                  "level, no fold guard, every point attached (the paper's method); **robust**: the isolated points "
                  "left out (fewer than 8 others within 2.5 times the median distance to the 8th nearest), the "
                  "robust kernel (3 MAD) at the default lambda "
                  "(0.5 sqrt(n / 10^4)) with the default fold guard (the stiffness doubled around the folds while a "
                  "solve would turn a model triangle over), 3 iterations, one level; **default** (`dffd fit`'s): the same, coarse to "
                  "fine (the 60-vertex mesh, 3 iterations, then its subdivision, 1 iteration and up to 5 more while "
                  "the median distance falls by over 10% an iteration or the model moves by over 0.004 L).\n\n";
            md += "| shape | scan | points | start | paper: mean / p95, inv, time | robust | default | paper / default "
                  "|\n|---|---|---|---|---|---|---|---|\n";
            auto cell = [&](const Table& t, const std::vector<size_t>& r) {
                if (r.empty()) return std::string("-");
                const size_t i = r.back();
                return fmt("%.2f", 1000 * t.num(i, "surf_mean_over_L")) + " / " +
                       fmt("%.1f", 1000 * t.num(i, "surf_p95_over_L")) + ", " + t.str(i, "inverted") + ", " +
                       fmt("%.1f ms", 1000 * t.num(i, "seconds"));
            };
            for (const Table& t : suite) {
                std::vector<std::pair<std::string, std::string>> cases;  // (scan, points), in order
                for (size_t r = 0; r < t.rows.size(); ++r) {
                    const std::pair<std::string, std::string> c{t.str(r, "scan"), t.str(r, "points")};
                    if (std::find(cases.begin(), cases.end(), c) == cases.end()) cases.push_back(c);
                }
                for (const auto& c : cases) {
                    const auto rows = [&](const char* m, const char* it) {
                        std::vector<std::pair<const char*, std::string>> w{{"scan", c.first}, {"points", c.second},
                                                                           {"method", m}};
                        if (it) w.push_back({"iteration", it});
                        std::vector<size_t> r = select(t, w);
                        if (!it) {  // the last row (the whole fit)
                            std::vector<size_t> timed;
                            for (size_t i : r)
                                if (!t.str(i, "seconds").empty()) timed.push_back(i);
                            return timed;
                        }
                        return r;
                    };
                    const std::vector<size_t> p = rows("paper", "3"), rb = rows("robust:auto", "3"),
                                              d = rows("default", nullptr), s0 = rows("paper", "0");
                    std::string ratio = "-";
                    if (!p.empty() && !d.empty())
                        ratio = fmt("%.2fx", t.num(p.back(), "surf_mean_over_L") / t.num(d.back(), "surf_mean_over_L"));
                    md += "| " + t.str(0, "shape") + " | " + c.first + " | " + c.second + " | " +
                          (s0.empty() ? "-" : fmt("%.2f", 1000 * t.num(s0[0], "surf_mean_over_L"))) + " | " +
                          cell(t, p) + " | " + cell(t, rb) + " | " + cell(t, d) + " | " + ratio + " |\n";
                }
            }
            md += "\n";
        }
    }

    // ---- the man's ceilings (bench_suite --scans clean,inliers: accuracy_ceiling*.csv) ---------
    {
        const Table noisy = load(rep.dir, "accuracy_head_man");
        std::vector<Table> tabs;
        for (const char* name : {"accuracy_ceiling", "accuracy_ceiling_split"}) {
            Table t = load(rep.dir, name);
            if (t.loaded) tabs.push_back(t);
        }
        if (!tabs.empty()) {
            md += "## What bounds the man's fit\n\n"
                  "The man's head (`head_man`) fitted on better data than the suite's: 'clean' (no noise, no outliers) "
                  "and 'inliers' (the noise, no outliers), the back missing as in the suite, with the coarse-to-fine "
                  "fit taken to a third level of 960 controls and 8 iterations there (`levels=60/240/960`, no "
                  "weights), with and without the fold guard (`:allow`: the paper's unguarded steps). "
                  "accuracy_ceiling_split: the model with every triangle split into four (4 times the vertices). "
                  "Means in thousandths of L; target -> model and model -> target: each direction's mean alone; "
                  "the last column: the paper's method on the suite's noisy scan of the same size over this mean "
                  "(issue 12's target: 2x).\n\n"
                  "| file | scan | points | method | mean | target -> model | model -> target | inv | time | "
                  "paper (noisy) / this |\n|---|---|---|---|---|---|---|---|---|---|\n";
            for (const Table& t : tabs) {
                std::vector<std::vector<std::string>> keys;  // (scan, points, method), in order
                for (size_t r = 0; r < t.rows.size(); ++r) {
                    const std::vector<std::string> k{t.str(r, "scan"), t.str(r, "points"), t.str(r, "method")};
                    if (std::find(keys.begin(), keys.end(), k) == keys.end()) keys.push_back(k);
                }
                for (const auto& k : keys) {
                    const std::vector<size_t> of_k = select(t, {{"scan", k[0]}, {"points", k[1]}, {"method", k[2]}});
                    std::vector<size_t> timed;  // the paper's at 3 iterations; the others' last (timed) row
                    for (size_t q : of_k)
                        if (!t.str(q, "seconds").empty() && (k[2] != "paper" || t.str(q, "iteration") == "3"))
                            timed.push_back(q);
                    if (timed.empty()) continue;
                    const size_t i = timed.back();
                    const std::vector<size_t> p =
                        select(noisy, {{"scan", "noisy"}, {"points", k[1]}, {"method", "paper"}, {"iteration", "3"}});
                    md += "| " + t.name + " | " + k[0] + " | " + k[1] + " | `" + k[2] + "` | " +
                          fmt("%.2f", 1000 * t.num(i, "surf_mean_over_L")) + " | " +
                          fmt("%.2f", 1000 * t.num(i, "surf_target_over_L")) + " | " +
                          fmt("%.2f", 1000 * t.num(i, "surf_model_over_L")) + " | " + t.str(i, "inverted") + " | " +
                          fmt("%.3f s", t.num(i, "seconds")) + " | " +
                          (p.empty() ? std::string("-")
                                     : fmt("%.2fx", noisy.num(p.back(), "surf_mean_over_L") / t.num(i, "surf_mean_over_L"))) +
                          " |\n";
                }
            }
            md += "\n";
        }
    }

    // ---- memory -----------------------------------------------------------------------------
    // memory.csv: every case's arena high-water mark; the bytes per unit are the increments between
    // consecutive cases of one experiment (what one more vertex, observation or control point costs).
    std::string mem = "# " + rep.machine +
                      "\n# arena_bytes: the arena's high-water mark of each case (see the source CSV);"
                      " per_*: the increment over the previous case of the same experiment divided by the increment in"
                      " vertices, observations or control points (empty for the first case)\n"
                      "experiment,source,vertices,controls,observations,arena_bytes,bytes_per_vertex,"
                      "bytes_per_observation,bytes_per_control\n";
    md += "## Memory\n\nThe arena's high-water mark (the one caller-provided buffer, sized from the limits):\n\n"
          "| case | arena | per unit |\n|---|---|---|\n";
    auto memory = [&](const char* key, const char* experiment, const Table& t, const std::vector<size_t>& rows,
                      const char* vcol, const char* ccol, const char* ocol, const char* acol, int unit) {
        double pv = 0, pc = 0, po = 0, pa = 0;
        bool first = true;
        for (size_t r : rows) {
            const double v = vcol ? t.num(r, vcol) : std::nan(""), c = ccol ? t.num(r, ccol) : std::nan("");
            const double o = ocol ? t.num(r, ocol) : std::nan("");
            double a = t.num(r, acol);
            if (!std::strcmp(acol, "arena_bytes_per_point")) a *= v;
            if (!std::isfinite(a)) continue;
            std::string per[3];
            const double cur[3] = {v, o, c}, prev[3] = {pv, po, pc};
            for (int k = 0; k < 3; ++k)
                if (!first && std::isfinite(cur[k]) && cur[k] != prev[k])
                    per[k] = fmt("%.1f", (a - pa) / (cur[k] - prev[k]));
            auto cell = [](double x) { return std::isfinite(x) ? fmt("%.0f", x) : std::string(); };
            mem += std::string(key) + "," + t.name + ".csv," + cell(v) + "," + cell(c) + "," + cell(o) + "," +
                   cell(a) + "," + per[0] + "," + per[1] + "," + per[2] + "\n";
            std::string label = experiment;
            if (std::isfinite(v)) label += ", " + fmt("%.0f", v) + " vertices";
            if (std::isfinite(c)) label += ", " + fmt("%.0f", c) + " controls";
            if (std::isfinite(o)) label += ", " + fmt("%.0f", o) + " observations";
            static const char* units[3] = {" B/vertex", " B/observation", " B/control"};
            md += "| " + label + " | " + bytes_str(a) + " | " + (per[unit].empty() ? "" : per[unit] + units[unit]) +
                  " |\n";
            pv = v, pc = c, po = o, pa = a;
            first = false;
        }
    };
    memory("freeze_head", "freeze, head", freeze, select(freeze, {{"impl", "dffd"}}), "vertices", "controls", nullptr,
           "arena_bytes", 2);
    memory("freeze_model_size", "freeze against model size", fmodel, select(fmodel, {{"impl", "dffd"}}), "vertices",
           "controls", nullptr, "arena_bytes", 0);
    memory("freeze_controls", "freeze against control points", fctrl, select(fctrl, {{"impl", "dffd"}}), "vertices",
           "controls", nullptr, "arena_bytes", 2);
    memory("fit_observations", "fit against observations", fig6b, select(fig6b, {{"impl", "dffd"}, {"threads", "1"}}),
           nullptr, "controls", "observations", "arena_bytes", 1);
    memory("fit_observations_2_threads", "fit against observations, 2 threads", fig6b,
           select(fig6b, {{"impl", "dffd"}, {"threads", "2"}}), nullptr, "controls", "observations", "arena_bytes", 1);
    memory("fit_controls", "fit against control points", fitctrl, select(fitctrl, {{"impl", "dffd"}, {"threads", "1"}}),
           nullptr, "controls", "observations", "arena_bytes", 2);
    memory("accuracy_controls", "fit, accuracy run", acc, select(acc, {{"iteration", "0"}}), nullptr, "controls",
           "observations", "arena_bytes", 2);
    memory("delaunay_uniform", "Delaunay, uniform", delaunay,
           select(delaunay, {{"impl", "dffd"}, {"distribution", "uniform"}}), "n", nullptr, nullptr,
           "arena_bytes_per_point", 0);
    md += "\nIn the Delaunay rows \"vertices\" are the points triangulated. Every figure: `memory.csv`.\n\n";
    {
        const std::string path = rep.dir + "/memory.csv", tmp = path + ".tmp";
        FILE* f = std::fopen(tmp.c_str(), "wb");
        const bool ok = f && std::fwrite(mem.data(), 1, mem.size(), f) == mem.size();
        if (f && std::fclose(f) != 0) ++rep.failures;
        if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
            std::remove(tmp.c_str());
            std::fprintf(stderr, "bench_report: cannot write %s\n", path.c_str());
            ++rep.failures;
        }
    }

    if (!rep.skipped.empty()) {
        md += "Plots not drawn: ";
        for (size_t i = 0; i < rep.skipped.size(); ++i) md += (i ? ", " : "") + rep.skipped[i];
        md += ".\n";
    }
    const std::string path = rep.dir + "/summary.md", tmp = path + ".tmp";
    FILE* f = std::fopen(tmp.c_str(), "wb");
    bool ok = f && std::fwrite(md.data(), 1, md.size(), f) == md.size();
    if (f) ok = std::fclose(f) == 0 && ok;
    if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
        std::remove(tmp.c_str());
        std::fprintf(stderr, "bench_report: cannot write %s\n", path.c_str());
        return 1;
    }
    std::fprintf(stderr, "bench_report: wrote summary.md, memory.csv and %zu plots in %s\n", rep.written.size(),
                 rep.dir.c_str());
    for (const std::string& m : missing)
        std::fprintf(stderr, "bench_report: %s missing: its rows are left out\n", m.c_str());
    return rep.failures ? 1 : 0;
}

// dffd_io: displacement files (dffd/io/displacements.h).
#include "dffd/io/displacements.h"

#include <cstdio>

#include "dffd/io/file.h"
#include "text.h"

namespace dffd_io {

namespace {

using text::Tok;

bool parse_impl(const char* d, size_t n, uint32_t n_controls, const text::Report& report, std::vector<double>& dP) {
    dP.assign(3 * static_cast<size_t>(n_controls), 0.0);
    std::vector<size_t> first_line(n_controls, 0);
    return text::for_each_record<4>(d, n, report, [&](size_t line, const Tok* t, size_t k) {
        if (k != 4) return report.line(line, "expected 'i dx dy dz' (4 values), got " + text::num(k) + " values");
        uint32_t idx = 0;
        if (!text::parse_index(t[0].b, t[0].e, idx))
            return report.line(line, "expected 'i dx dy dz': " + t[0].q() + " is not a control index");
        double v[3];
        for (int c = 0; c < 3; ++c)
            if (text::parse_real(t[1 + c].b, t[1 + c].e, v[c]) != text::Num::Ok)
                return report.line(line, "expected 'i dx dy dz': " + t[1 + c].q() + " is not a finite number");
        if (idx >= n_controls)
            return report.line(line, "control index " + text::num(idx) + " out of range (0.." +
                                         text::num(n_controls - 1) + ")");
        if (first_line[idx])
            return report.line(line, "control " + text::num(idx) + " given twice (first at line " +
                                         text::num(first_line[idx]) + ")");
        first_line[idx] = line;
        for (int c = 0; c < 3; ++c) dP[3 * static_cast<size_t>(idx) + c] = v[c];
        return true;
    });
}

// parse_impl with the control count bound.
struct Parser {
    uint32_t n_controls;
    bool operator()(const char* d, size_t n, const text::Report& report, std::vector<double>& dP) const {
        return parse_impl(d, n, n_controls, report, dP);
    }
};

}  // namespace

bool parse_displacements(const char* data, size_t size, const std::string& name, uint32_t n_controls,
                         std::vector<double>& dP, std::string& err) {
    return text::parse_with(Parser{n_controls}, data, size, name, dP, err);
}

bool read_displacements(const std::string& path, uint32_t n_controls, std::vector<double>& dP, std::string& err) {
    return text::read_with(Parser{n_controls}, path, dP, err);
}

bool write_displacements(const std::string& path, const double* dP, uint32_t n,
                         const std::vector<std::string>& comments, std::string& err) {
    std::string t;
    for (const std::string& c : comments) {
        t += "# ";
        for (char ch : c) t += static_cast<unsigned char>(ch) < 0x20 ? '?' : ch;
        t += '\n';
    }
    char line[128];
    for (uint32_t i = 0; i < n; ++i) {
        std::snprintf(line, sizeof line, "%u %.17g %.17g %.17g\n", i, dP[3 * static_cast<size_t>(i)],
                      dP[3 * static_cast<size_t>(i) + 1], dP[3 * static_cast<size_t>(i) + 2]);
        t += line;
    }
    return write_text(path, t, err);
}

}  // namespace dffd_io

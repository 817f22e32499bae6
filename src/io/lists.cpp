// dffd_io: index and value lists (dffd/io/lists.h).
#include "dffd/io/lists.h"

#include "text.h"

namespace dffd_io {

namespace {

using text::Tok;

struct IndexParser {
    uint32_t bound;
    bool operator()(const char* d, size_t n, const text::Report& report, std::vector<uint32_t>& out) const {
        out.clear();
        std::vector<size_t> first_line;
        return text::for_each_record<2>(d, n, report, [&](size_t line, const Tok* t, size_t k) {
            if (k != 1) return report.line(line, "expected one index per line, got " + text::num(k) + " values");
            uint32_t v = 0;
            if (!text::parse_index(t[0].b, t[0].e, v)) return report.line(line, t[0].q() + " is not an index");
            if (v >= bound)
                return report.line(line, "index " + text::num(v) + " out of range (0.." + text::num(bound - 1) + ")");
            if (first_line.size() <= v) first_line.resize((size_t)v + 1, 0);
            if (first_line[v])
                return report.line(line, "index " + text::num(v) + " given twice (first at line " +
                                             text::num(first_line[v]) + ")");
            first_line[v] = line;
            out.push_back(v);
            return true;
        });
    }
};

struct ValueParser {
    bool operator()(const char* d, size_t n, const text::Report& report, std::vector<double>& out) const {
        out.clear();
        return text::for_each_record<2>(d, n, report, [&](size_t line, const Tok* t, size_t k) {
            if (k != 1) return report.line(line, "expected one number per line, got " + text::num(k) + " values");
            double v = 0;
            if (text::parse_real(t[0].b, t[0].e, v) != text::Num::Ok)
                return report.line(line, t[0].q() + " is not a finite number");
            if (!(v >= 0.0)) return report.line(line, t[0].q() + " is negative");
            out.push_back(v);
            return true;
        });
    }
};

}  // namespace

bool parse_index_list(const char* data, size_t size, const std::string& name, uint32_t bound,
                      std::vector<uint32_t>& out, std::string& err) {
    return text::parse_with(IndexParser{bound}, data, size, name, out, err);
}

bool read_index_list(const std::string& path, uint32_t bound, std::vector<uint32_t>& out, std::string& err) {
    return text::read_with(IndexParser{bound}, path, out, err);
}

bool parse_value_list(const char* data, size_t size, const std::string& name, std::vector<double>& out,
                      std::string& err) {
    return text::parse_with(ValueParser{}, data, size, name, out, err);
}

bool read_value_list(const std::string& path, std::vector<double>& out, std::string& err) {
    return text::read_with(ValueParser{}, path, out, err);
}

}  // namespace dffd_io

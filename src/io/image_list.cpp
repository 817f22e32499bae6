// dffd_io: image lists (dffd/io/image_list.h).
#include "dffd/io/image_list.h"

#include "text.h"

namespace dffd_io {

namespace {

bool parse_impl(const char* d, size_t n, const text::Report& report, std::vector<ListedImage>& out) {
    text::Lines lines(d + text::bom_size(d, n), d + n, 0, text::Check::Controls, &report);
    const char *b = nullptr, *e = nullptr;
    while (lines.next(b, e)) {
        while (b < e && text::is_space(*b)) ++b;
        while (e > b && text::is_space(e[-1])) --e;
        if (b == e || *b == '#') continue;
        out.push_back({std::string(b, e), lines.line()});
    }
    if (lines.bad()) return false;
    return !out.empty() || report.file("no images listed");
}

}  // namespace

bool parse_image_list(const char* data, size_t size, const std::string& name, std::vector<ListedImage>& out,
                      std::string& err) {
    return text::parse_with(parse_impl, data, size, name, out, err);
}

bool read_image_list(const std::string& path, std::vector<ListedImage>& out, std::string& err) {
    if (!text::read_with(parse_impl, path, out, err)) return false;
    const size_t slash = path.find_last_of('/');
    const std::string dir = slash == std::string::npos ? "" : path.substr(0, slash + 1);
    for (ListedImage& image : out)
        if (image.path[0] != '/') image.path = dir + image.path;
    return true;
}

}  // namespace dffd_io

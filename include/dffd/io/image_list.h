// dffd_io: image lists, the images of `dffd texture --images`. One image path per line, white
// space around it trimmed; blank lines and lines starting with '#' are skipped (a '#' later in
// a line belongs to the path); a UTF-8 BOM and CRLF line ends are accepted; a control byte is
// an error. Messages are "<name>:<line>: <what>", or "<name>: no images listed".
#ifndef DFFD_IO_IMAGE_LIST_H
#define DFFD_IO_IMAGE_LIST_H

#include <cstddef>
#include <string>
#include <vector>

namespace dffd_io {

struct ListedImage {
    std::string path;
    size_t line;  // 1-based line in the list
};

// The paths as they are written.
bool parse_image_list(const char* data, size_t size, const std::string& name, std::vector<ListedImage>& out,
                      std::string& err);
// The list at `path`, relative image paths taken from the list's directory.
bool read_image_list(const std::string& path, std::vector<ListedImage>& out, std::string& err);

}  // namespace dffd_io

#endif

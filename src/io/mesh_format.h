// What the mesh formats of src/io share: the parse entry, bounded reservations, fan
// triangulation, coordinate messages, the sniffers' first token and the writers' checks and
// number formatting. Internal to src/io.
#ifndef DFFD_SRC_IO_MESH_FORMAT_H
#define DFFD_SRC_IO_MESH_FORMAT_H

#include <charconv>
#include <cstdint>
#include <string>
#include <vector>

#include "dffd/io/mesh.h"
#include "text.h"

namespace dffd_io {
namespace mesh {

// The end of a line-by-line text format: false after a bad line, "no vertices" (at the last line)
// for a file without any.
bool text_end(const text::Lines& lines, const text::Report& report, const Mesh& m);

// Bounded reservation: `count` items, but never more than `bytes / min_bytes` of them.
template <class T>
void reserve_bounded(std::vector<T>& v, uint64_t count, size_t bytes, size_t min_bytes, size_t per_item) {
    const uint64_t cap = bytes / (min_bytes ? min_bytes : 1) + 1;
    if (count > cap) count = cap;
    v.reserve(static_cast<size_t>(count) * per_item);
}

// A polygon's corners in order, fan-triangulated into tri as they come.
class Fan {
public:
    explicit Fan(std::vector<uint32_t>& tri) : tri_(tri) {}
    void add(uint32_t v) {
        if (n_ == 0) {
            first_ = v;
        } else if (n_ >= 2) {
            tri_.push_back(first_);
            tri_.push_back(prev_);
            tri_.push_back(v);
        }
        prev_ = v;
        ++n_;
    }
    uint64_t corners() const { return n_; }

private:
    std::vector<uint32_t>& tri_;
    uint32_t first_ = 0, prev_ = 0;
    uint64_t n_ = 0;
};

// The problem with a coordinate token that did not read as a finite number.
std::string coord_problem(text::Num r, const text::Tok& t);

// The start of a text format's data past the BOM; false (an "empty file" at line 1) when there is
// nothing else.
bool text_body(const char* d, size_t n, const text::Report& report, const char*& body);

// The first token of the first line with content (BOM, blank lines and '#' comments skipped,
// nothing checked); false when there is none.
bool first_token(const char* d, size_t n, text::Tok& t);

// The writers' refusal of a mesh they cannot write: ragged arrays, no vertices, a non-finite
// coordinate, an index out of range, colours not one per vertex.
bool check_writable(const std::string& path, const Mesh& m, std::string& err);

// Runs a writer; an exhausted heap becomes "<path>: out of memory while writing".
template <class Write>
bool guard_write(const std::string& path, std::string& err, Write write) {
    try {
        return write();
    } catch (const std::bad_alloc&) {
        err = text::message(path, text::Where::file(), "out of memory while writing");
        return false;
    }
}

// Shortest round-trip decimal form of v (std::to_chars): parse_real gives back the same bits.
inline char* put_double(char* p, double v) { return std::to_chars(p, p + 32, v).ptr; }
inline char* put_uint(char* p, uint64_t v) { return std::to_chars(p, p + 24, v).ptr; }

}  // namespace mesh
}  // namespace dffd_io

#endif

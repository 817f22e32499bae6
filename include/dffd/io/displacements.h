// dffd_io: displacement files, the control points' moves of `dffd deform --displacements` and
// `dffd animate`, written by `dffd fit --displacements`.
//
// One line "i dx dy dz" per moved control point: a 0-based control index (the box corners, when
// present, follow the control mesh's vertices) and its displacement. '#' starts a comment,
// blank lines are skipped, a UTF-8 BOM and CRLF line ends are accepted; a control byte outside
// a comment is an error. Control points not listed stay put; one listed twice is an error.
// Numbers as in the other text formats (dffd/io/landmarks.h). Messages are
// "<name>:<line>: <what>".
#ifndef DFFD_IO_DISPLACEMENTS_H
#define DFFD_IO_DISPLACEMENTS_H

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace dffd_io {

// dP gets 3 per control point (n_controls of them), 0 where none is given.
bool parse_displacements(const char* data, size_t size, const std::string& name, uint32_t n_controls,
                         std::vector<double>& dP, std::string& err);
bool read_displacements(const std::string& path, uint32_t n_controls, std::vector<double>& dP, std::string& err);

// Writes every control point 0..n-1 of dP (3 per point) with 17 significant digits, so that they
// read back to the same doubles, after the comment lines (each written as "# <line>", control
// bytes in them shown as '?'). Atomic.
bool write_displacements(const std::string& path, const double* dP, uint32_t n,
                         const std::vector<std::string>& comments, std::string& err);

}  // namespace dffd_io

#endif

// dffd_io: MeshLab picked-points (.pp) files, for `dffd align --pp-model/--pp-target`.
//
// XML: a <PickedPoints> root holding <point x=".." y=".." z=".." name=".." active="1"/> elements
// (any order, other elements such as <DocumentData> ignored). x, y, z and name are required;
// active is "1"/"0" (or "true"/"false"), default 1. Comments, a <?xml?> declaration, <!DOCTYPE
// PickedPoints> and the five predefined and numeric character entities are understood; anything
// that is not well-formed (unterminated tag, mismatched end tag, unquoted or repeated attribute,
// unknown entity, a second root) is an error. A UTF-8 BOM is skipped. Messages are
// "<name>:<line>: <what>", or "<name>: <what>" for a whole-file problem.
#ifndef DFFD_IO_PP_H
#define DFFD_IO_PP_H

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace dffd_io {

struct PickedPoint {
    std::string name;
    double xyz[3];
    bool active;
    size_t line;  // line of the <point> tag
};

// All <point> elements, active or not, in file order.
bool parse_pp(const char* data, size_t size, const std::string& name, std::vector<PickedPoint>& out,
              std::string& err);
bool read_pp(const std::string& path, std::vector<PickedPoint>& out, std::string& err);

// The active points of two files matched by name: pairs (index in a, index in b), in a's order.
// Fails, naming the file and line, when a name appears twice among one file's active points or
// an active point has no active point of its name in the other file.
bool match_pp(const std::vector<PickedPoint>& a, const std::string& a_name, const std::vector<PickedPoint>& b,
              const std::string& b_name, std::vector<std::pair<size_t, size_t>>& pairs, std::string& err);

}  // namespace dffd_io

#endif

// dffd_io: one-column lists, one record per line ('#' comments and blank lines skipped, as every
// text format of dffd/io): indices (a triangle mask for `dffd fit --mask`) and values (per-point
// weights for `dffd fit --point-weights`). Messages "<name>:<line>: <what>".
#ifndef DFFD_IO_LISTS_H
#define DFFD_IO_LISTS_H

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace dffd_io {

// Indices below `bound`, each at most once (in file order).
bool parse_index_list(const char* data, size_t size, const std::string& name, uint32_t bound,
                      std::vector<uint32_t>& out, std::string& err);
bool read_index_list(const std::string& path, uint32_t bound, std::vector<uint32_t>& out, std::string& err);

// Finite numbers >= 0 (in file order).
bool parse_value_list(const char* data, size_t size, const std::string& name, std::vector<double>& out,
                      std::string& err);
bool read_value_list(const std::string& path, std::vector<double>& out, std::string& err);

}  // namespace dffd_io

#endif

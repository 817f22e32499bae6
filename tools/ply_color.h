// dffd file formats: per-vertex colours in PLY (the "red", "green" and "blue" vertex
// properties), written by `dffd texture` and read by `dffd render --colors`.
//
// The geometry of such a file is read by meshio's read_mesh like any PLY (it skips the colour
// properties); this reader walks the same file for the colours alone. Colour types: uchar/uint8
// (0..255 as is), the other integer types (0..255, else an error), ushort/uint16 (0..65535,
// scaled to 0..255) and float/double (0..1, scaled to 0..255; values outside are clamped, a NaN
// is an error). ascii and binary (both byte orders) PLY 1.0, elements in any order.
// Messages: "<name>:<line>: <what>" in the header, "<name>: vertex <i>: <what>" in the data.
//
// Outside the core, in dffd_io.
#ifndef DFFD_TOOLS_PLY_COLOR_H
#define DFFD_TOOLS_PLY_COLOR_H

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "meshio.h"

namespace dffd_io {

// The vertex colours (3 bytes per vertex, R G B) of a PLY file. Returns true with has = false and
// rgb empty when the file is PLY without them (or with only some of the three), true with
// has = true when it has all three, false with err when the file or the colours are malformed.
bool parse_ply_colors(const char* data, size_t size, const std::string& name, std::vector<uint8_t>& rgb, bool& has,
                      std::string& err);
bool read_ply_colors(const std::string& path, std::vector<uint8_t>& rgb, bool& has, std::string& err);

// Writes the mesh with one colour per vertex (rgb: 3 bytes per vertex), atomically: binary
// little-endian (ascii when `ascii`), vertex x, y, z as double and red, green, blue as uchar, face
// list uchar/uint32. The mesh is checked as write_ply checks it, and rgb's size against it.
bool write_ply_colored(const std::string& path, const Mesh& m, const std::vector<uint8_t>& rgb, bool ascii,
                       std::string& err);

}  // namespace dffd_io

#endif

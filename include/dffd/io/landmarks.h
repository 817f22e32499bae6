// dffd_io formats for alignment and 2D observations: 3D landmark pairs, 2D observations (picks)
// and cameras (3x4 projection matrices), one record per line.
//
// Outside the core, used by `dffd align` and `dffd fit`. As in dffd/io/mesh.h, parse_* read a
// whole file held in memory and read_* load it through the platform layer first; every message
// is "<name>:<line>: <what>" (or "<name>: <what>" for a whole-file problem). Numbers are read
// locale-independently and a token must be a number as a whole; nan, inf and overflowing values
// are errors, underflowing ones read as a signed zero. A UTF-8 BOM and CRLF line ends are
// accepted; '#' starts a comment (to the end of the line) and blank lines are skipped; a control
// byte outside a comment is an error. Indices are 0-based.
//
//   landmarks3d    "k x y z": model vertex k corresponds to the target point (x, y, z).
//   observations2d "k c u v": model vertex k is seen at pixel (u, v) in camera c.
//   cameras        12 numbers per line: the 3x4 projection matrix P, row-major, mapping (X, 1) to
//                  (u w, v w, w); camera index = order of the camera lines (comments and blank
//                  lines do not count). Its left 3x3 must not be singular (|det| > 1e-12 |M|_F^3).
#ifndef DFFD_IO_LANDMARKS_H
#define DFFD_IO_LANDMARKS_H

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace dffd_io {

struct Landmark3d {
    uint32_t vertex;
    double xyz[3];
    size_t line;  // 1-based line in the file
};

struct Observation2d {
    uint32_t vertex;
    uint32_t camera;
    double u, v;
    size_t line;  // 1-based line in the file
};

// Parsers (an empty file, or one with comments only, gives an empty list: callers decide).
bool parse_landmarks3d(const char* data, size_t size, const std::string& name, std::vector<Landmark3d>& out,
                       std::string& err);
bool parse_observations2d(const char* data, size_t size, const std::string& name,
                          std::vector<Observation2d>& out, std::string& err);
// cameras: 12 values per camera, in file order. An empty file is an error ("no cameras").
bool parse_cameras(const char* data, size_t size, const std::string& name, std::vector<double>& cameras,
                   std::string& err);

bool read_landmarks3d(const std::string& path, std::vector<Landmark3d>& out, std::string& err);
bool read_observations2d(const std::string& path, std::vector<Observation2d>& out, std::string& err);
bool read_cameras(const std::string& path, std::vector<double>& cameras, std::string& err);

// Range and duplicate checks against the model and the cameras, with the file and line in the
// message: vertex < n_vertices, camera < n_cameras, no vertex given twice (landmarks), no
// (vertex, camera) given twice (observations).
bool check_landmarks3d(const std::string& name, const std::vector<Landmark3d>& l, size_t n_vertices,
                       std::string& err);
bool check_observations2d(const std::string& name, const std::vector<Observation2d>& o, size_t n_vertices,
                          size_t n_cameras, std::string& err);

}  // namespace dffd_io

#endif

// What an OBJ or PLY file holds besides its positions (dffd/io/mesh.h, ReadOptions::keep_source):
// made by the readers (obj.cpp, ply.cpp), given back by the writers around new positions
// (source.cpp). Internal to src/io.
#ifndef DFFD_SRC_IO_SOURCE_H
#define DFFD_SRC_IO_SOURCE_H

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "dffd/io/mesh.h"

namespace dffd_io {

struct MeshSource {
    enum class Kind { Obj, Ply } kind = Kind::Obj;
    uint64_t vertices = 0, triangles = 0;
    uint64_t tri_hash = 0;  // of the mesh's triangles as read (the writer checks the match)

    // ---- OBJ: the file's text (BOM removed), with the spans the writer replaces
    struct Span {
        size_t begin = 0;  // the line's first byte (its keyword)
        size_t tail = 0;   // the first byte after its third number
        bool ok = true;    // false: the line did not have three numbers (written as it was)
    };
    std::string text;
    std::vector<Span> v, vn;         // per vertex, per vn line
    std::vector<int64_t> corner_vn;  // 3 per triangle: 0-based vn index, or -1
    std::vector<int64_t> corner_vt;  // 3 per triangle: 0-based vt index, or -1
    std::vector<double> vt;          // 2 per vt line (u, v); NaN when unreadable
    std::vector<int32_t> tri_material;     // per triangle: index into materials, or -1
    std::vector<std::string> materials;    // usemtl names, in order of first use
    std::vector<std::string> mtllibs;      // mtllib file names, in order

    // ---- PLY: the header and every value
    enum class Encoding { Ascii, LE, BE } encoding = Encoding::Ascii;
    // Types, in the reader's order: char, uchar, short, ushort, int, uint, float, double.
    struct Prop {
        std::string name;
        bool list = false;
        uint8_t type = 6, count = 1;
    };
    struct Elem {
        std::string name;
        uint64_t count = 0;
        std::vector<Prop> props;
        std::vector<double> values;  // per instance, per property: the value, or a list's count then items
    };
    std::vector<std::string> header;  // the lines between "ply" and "end_header" (CR dropped)
    std::vector<int> header_role;     // per header line: -2 the format line, 0..5 the property x y z nx ny nz, -1 other
    std::vector<Elem> elems;
    int vertex = -1;                  // index of the vertex element
    int slot[6] = {-1, -1, -1, -1, -1, -1};  // vertex property index of x, y, z, nx, ny, nz
};

namespace source {

uint64_t hash_triangles(const std::vector<uint32_t>& tri);
// Area-weighted vertex normals (unnormalised sums of the triangles' cross products).
void normal_sums(const Mesh& m, std::vector<double>& sums);
// Whether the mesh still matches its source (vertex count, triangles): false with err.
bool matches(const std::string& path, const Mesh& m, const MeshSource& s, std::string& err);
bool write_obj_source(const std::string& path, const Mesh& m, const MeshSource& s, std::string& err);
bool write_ply_source(const std::string& path, const Mesh& m, const MeshSource& s, const WriteOptions& o,
                      std::string& err);

}  // namespace source
}  // namespace dffd_io

#endif

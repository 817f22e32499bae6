// dffd_io meshes and point sets: the Mesh, the table of mesh formats (xyz, OBJ, OFF, PLY) and
// reading and writing by file name or content.
//
// Outside the core: the core never touches files. Readers parse a whole file held in memory
// (parse_*), so the fuzzers can drive them without a file system; read_* load the file through
// the platform layer first (dffd/io/file.h). Every error message names the file and the line (text
// formats) or the byte offset (binary PLY) and what is wrong, e.g.
//     "head.obj:12: face index 9 out of range (1..8)"
// Writers go through the platform layer's atomic output: a failed write leaves no file behind.
//
// A new mesh format is one file, src/io/<format>.cpp, defining its MeshFormat (name, extensions,
// sniffer, parser, writer), and one entry in the table of src/io/mesh.cpp.
#ifndef DFFD_IO_MESH_H
#define DFFD_IO_MESH_H

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace dffd_io {

// Everything an OBJ or PLY file holds but its vertex positions, kept by a read with
// ReadOptions::keep_source so that a writer of the same format gives it back around new positions
// (see write_obj, write_ply). Opaque: made by the readers, used by the writers and the queries
// below.
struct MeshSource;

// What a mesh carries beyond its geometry, each empty unless a reader was asked for it
// (ReadOptions) and the file has it. The writers of formats that hold an attribute write it
// when it is present. Attributes to come (texture coordinates and normals, groups and
// materials, further PLY properties) join these members, so code that knows only the geometry
// stays as it is.
struct MeshAttributes {
    std::vector<uint8_t> rgb;  // colour per vertex: red, green, blue (0..255), or empty
    // ReadOptions::point_columns: the numbers after x y z on each line of an xyz file, `columns`
    // per point (every line has as many), row-major; empty and 0 otherwise.
    std::vector<double> extra;
    size_t columns = 0;
    // ReadOptions::keep_source: the rest of the file, for the writers; null when the file has
    // nothing but positions and triangles (OBJ: only "v x y z" and "f a b c" lines; PLY: only the
    // vertex x, y, z and the face's index list, no comment), so such a mesh is written as before.
    // Shared between copies of the mesh; it never changes once read.
    std::shared_ptr<const MeshSource> source;
};

struct Mesh {
    std::vector<double> xyz;    // 3 per vertex
    std::vector<uint32_t> tri;  // 3 per triangle, 0-based (polygons are fan-triangulated)
    MeshAttributes attributes;
    size_t vertex_count() const { return xyz.size() / 3; }
    size_t triangle_count() const { return tri.size() / 3; }
};

// The attributes a read should keep (the geometry is always read).
struct ReadOptions {
    bool vertex_colors = false;  // PLY "red", "green", "blue" vertex properties into rgb
    bool point_columns = false;  // xyz: the columns after the coordinates into extra (finite numbers)
    bool keep_source = false;    // OBJ, PLY: everything but the positions into attributes.source
};

// How write_mesh writes a PLY file. Default: a mesh read from a PLY file with keep_source (and
// something to keep) is written with that file's encoding and coordinate type; any other mesh as
// binary little-endian with double coordinates. Coordinates are x, y, z and the normals nx, ny,
// nz (an integer type among them becomes double by default); every other property keeps its type.
struct WriteOptions {
    enum class Encoding { Default, Ascii, Binary };
    enum class Precision { Default, Float, Double };
    Encoding ply_encoding = Encoding::Default;
    Precision ply_precision = Precision::Default;
};

// The format whose file the mesh's source came from ("OBJ", "PLY"), or null when it has none.
const char* source_format(const Mesh& m);

// An OBJ source's texture mapping: the texture coordinates of every triangle corner and the
// material of every triangle, with the materials' diffuse maps.
struct ObjTexture {
    std::vector<double> uv;           // 6 per triangle of Mesh::tri (u, v per corner); NaN: no vt
    std::vector<int32_t> material;    // per triangle: index into maps, or -1 (no textured material)
    std::vector<std::string> maps;    // per material used: the map_Kd image path (as the .mtl says it,
                                      // resolved against the .mtl's directory)
    std::vector<std::string> names;   // the materials' names, as maps
};
// Reads the mapping of an OBJ mesh read with keep_source from `obj_path` (its mtllib files are
// read relative to its directory). True with `out.maps` empty when the mesh has no texture (no
// vt, no mtllib or no map_Kd); false with err for a .mtl that cannot be read or is malformed.
bool obj_texture(const Mesh& m, const std::string& obj_path, ObjTexture& out, std::string& err);

// A mesh format: one entry of the table.
struct MeshFormat {
    const char* name;               // as messages name it: "OBJ", "xyz"
    const char* const* extensions;  // lower case, without the dot; null-terminated
    bool faces;                     // false for a point format (read_mesh refuses it)
    bool vertex_colors;             // its reader can keep ReadOptions::vertex_colors
    // Whether a file's first bytes look like this format (for a name that says nothing).
    bool (*sniff)(const char* data, size_t size);
    // The parser proper: a whole file held in memory (never null) into a fresh mesh. Call it
    // through parse_mesh, which adds the guarantees below (out empty on failure, ...).
    bool (*parse)(const char* data, size_t size, const std::string& name, const ReadOptions& options, Mesh& fresh,
                  std::string& err);
    // Writes atomically; null for a format that is only read.
    bool (*write)(const std::string& path, const Mesh& mesh, std::string& err);
};

// The table, in the order the sniffers are tried: `count` formats.
const MeshFormat* const* mesh_formats(size_t& count);
// The format named by the file name's extension (case-insensitive: .xyz/.txt/.pts, .obj, .off,
// .ply), or null.
const MeshFormat* mesh_format_for(const std::string& path);
// The format whose sniffer accepts the data, or null.
const MeshFormat* sniff_mesh_format(const char* data, size_t size);
// Whether write_mesh can write `path` (its extension names a format with a writer).
bool can_write_mesh(const std::string& path);

// Parsers over an in-memory file. `name` is used only in messages. Return true on success; on
// failure return false with `err` set and `out` left empty. A UTF-8 BOM and CRLF line ends are
// accepted. Every coordinate must be finite; every face index in range; declared counts must
// match the content and can never make the parser allocate more than the data can hold.
// Text must be UTF-8 without control bytes (other than tab, LF, VT, FF, CR). Numbers are read
// locale-independently and a token must be a number as a whole ("1.0abc" is an error); a value
// that underflows reads as a signed zero, one that overflows (1e999), nan or inf is an error.
// Messages: "<name>:<line>: <what>", or "<name>: byte <offset>: <what>" in binary PLY data.
// The parsers accept a file with vertices and no faces (read_mesh then refuses it).
//
// xyz: "x y z" per line, further columns (numbers) ignored; '#' comments and blank lines.
// OBJ: "v x y z [w | r g b ...]" (extras ignored), "f" with a, a/b, a/b/c, a//c and negative
//      (relative) indices, polygons fan-triangulated; vt/vn/vp/g/o/s/usemtl/mtllib/l/p and the
//      other statements of the OBJ spec (curves, surfaces, ...) ignored; '#' comments anywhere;
//      a face may refer only to vertices defined before it; other keywords are errors; no '\'
//      line continuation.
// OFF: header [ST][C][N]OFF (OFF, COFF, NOFF, CNOFF, STOFF, STCOFF, STNOFF, STCNOFF), counts on
//      the header line or the next one ("V F [E]"), one vertex per line (extra values ignored),
//      one face per line "n i0 .. i(n-1) [colour]", fan-triangulated. 4OFF, nOFF and binary OFF
//      are rejected. Data after the declared faces is an error.
// PLY: format ascii / binary_little_endian / binary_big_endian 1.0; element "vertex" with scalar
//      x, y, z of any type (char..double and int8..float64), element "face" with a list
//      "vertex_indices" or "vertex_index" of integer type; every other property and element
//      skipped; comment/obj_info ignored; elements in any order. ascii: one element per line.
//      With ReadOptions::vertex_colors, the vertex properties red, green and blue (all three,
//      else none) go into attributes.rgb: uchar/uint8 as they are, the other integer types
//      0..255 (else an error), ushort/uint16 0..65535 scaled to 0..255, float/double 0..1 scaled
//      to 0..255 (values outside clamped, a NaN an error); "<name>: vertex <i>: <what>".
bool parse_mesh(const MeshFormat& format, const char* data, size_t size, const std::string& name,
                const ReadOptions& options, Mesh& out, std::string& err);
bool parse_xyz(const char* data, size_t size, const std::string& name, Mesh& out, std::string& err);
bool parse_obj(const char* data, size_t size, const std::string& name, Mesh& out, std::string& err);
bool parse_off(const char* data, size_t size, const std::string& name, Mesh& out, std::string& err);
bool parse_ply(const char* data, size_t size, const std::string& name, Mesh& out, std::string& err);

// Reads a mesh (OBJ, OFF, PLY; by extension, else by content: "ply" first line, an OFF header,
// an OBJ statement, or a number for xyz) with at least one triangle. Messages start with `path`.
bool read_mesh(const std::string& path, Mesh& out, std::string& err, const ReadOptions& options = ReadOptions());
// Reads points: an xyz file, or the vertices of a mesh file (faces are then dropped). With
// ReadOptions::point_columns an xyz file's further columns go into attributes.extra (a mesh
// file's points have none).
bool read_points(const std::string& path, Mesh& out, std::string& err, const ReadOptions& options = ReadOptions());

// Writers (atomic). A mesh with a source of the writer's format (ReadOptions::keep_source) is
// written as that file with the mesh's positions: OBJ: every line as it was (LF line ends, no
// BOM) except each "v" line, which becomes "v x y z" and what followed its third coordinate
// (a w, a colour, a comment), and each "vn" line, recomputed: the unit sum of the area-weighted
// normals of the triangles (of the fan-triangulated faces) with a corner that refers to it, so a
// normal shared by the corners around a vertex becomes that vertex's area-weighted normal and a
// per-face normal the face's; a vn no face refers to, or whose triangles have no area, is kept.
// PLY: the header's lines (comments, obj_info, every element and property) and every value as
// they were, except x, y, z and, when the vertices have all three, nx, ny, nz: the vertex's
// area-weighted normal (unchanged where its triangles have no area); the encoding and the
// coordinates' type as WriteOptions says. The source must match the mesh (same vertex count
// and triangles), else the write is refused. A source of the other format is ignored.
// Without a source: OBJ: "v x y z", "f a b c" 1-based. PLY: binary little-endian (ascii when
// `ascii` is true), vertex x,y,z as double (then red, green, blue as uchar when the mesh has
// colours), face list uchar/uint32. Text coordinates are written with std::to_chars in the
// shortest form that reads back to the same double (so write + parse is bit-exact, "-0"
// included) and independent of the C locale. A mesh with no vertices, non-finite coordinates,
// out-of-range indices, colours not one per vertex or ragged arrays is refused before anything
// is written; a failed write leaves neither the file nor a temporary.
bool write_obj(const std::string& path, const Mesh& m, std::string& err);
bool write_ply(const std::string& path, const Mesh& m, bool ascii, std::string& err);
bool write_ply(const std::string& path, const Mesh& m, const WriteOptions& options, std::string& err);
// Writes the mesh in the format of path's extension (.obj or .ply).
bool write_mesh(const std::string& path, const Mesh& m, std::string& err);
bool write_mesh(const std::string& path, const Mesh& m, const WriteOptions& options, std::string& err);

}  // namespace dffd_io

#endif

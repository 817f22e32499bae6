// The checks the four mesh-reader targets share: what dffd/io/mesh.h promises about a parse,
// success or failure, and the two oracles against a false failure (issue 14):
//   - a generated file (fuzz_gen.h): valid by the format's documentation, so the reader must
//     accept it and give back exactly its values;
//   - the writer's output (OBJ and PLY): a mesh the reader accepted, written by dffd_io's
//     writer, must read back to the same bits (a refusal there is a false failure too).
#ifndef DFFD_TESTS_FUZZ_MESH_H
#define DFFD_TESTS_FUZZ_MESH_H

#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>

#include "dffd/io/file.h"
#include "dffd/io/mesh.h"
#include "fuzz_check.h"
#include "fuzz_gen.h"

namespace fuzz {

// A parser over bytes in memory with the read options (the PLY colours).
using MeshParse = bool (*)(const char*, size_t, const std::string&, const dffd_io::ReadOptions&, dffd_io::Mesh&,
                           std::string&);

// What a parse must satisfy: on failure a message that starts with the name and nothing in
// `out`; on success whole vertices and triangles, at least one vertex, finite coordinates,
// triangle indices in range, and colours either absent or one per vertex.
inline void check_mesh_result(bool ok, const std::string& name, const dffd_io::Mesh& m, const std::string& err) {
    if (!ok) {
        FUZZ_CHECK(err.size() > name.size() && err.compare(0, name.size(), name) == 0);
        FUZZ_CHECK(m.xyz.empty() && m.tri.empty() && m.attributes.rgb.empty());
        return;
    }
    FUZZ_CHECK(m.xyz.size() % 3 == 0 && m.tri.size() % 3 == 0);
    FUZZ_CHECK(!m.xyz.empty());  // every reader refuses a file without vertices
    for (double v : m.xyz) FUZZ_CHECK(std::isfinite(v));
    const size_t nv = m.vertex_count();
    for (uint32_t i : m.tri) FUZZ_CHECK(i < nv);
    FUZZ_CHECK(m.attributes.rgb.empty() || m.attributes.rgb.size() == m.xyz.size());
}

// Parses and checks. A stale mesh in `out` must be replaced, not appended to.
inline bool parse_checked(MeshParse parse, const char* data, size_t size, const std::string& name,
                          const dffd_io::ReadOptions& options, dffd_io::Mesh& m, std::string& err) {
    m.xyz.assign(3, 7.0);
    m.tri.assign(3, 99u);
    m.attributes.rgb.assign(3, 5);
    err = "stale";
    const bool ok = parse(data, size, name, options, m, err);
    check_mesh_result(ok, name, m, err);
    return ok;
}

// The same mesh, bit for bit (a -0 is not a 0).
inline void check_same_mesh(const dffd_io::Mesh& got, const dffd_io::Mesh& want) {
    FUZZ_CHECK(same_bits(got.xyz, want.xyz));
    FUZZ_CHECK(got.tri == want.tri);
    FUZZ_CHECK(got.attributes.rgb == want.attributes.rgb);
}

// A scratch directory for the writers' round trips (tmpfs when there is one), removed at exit.
inline const std::string& scratch_dir() {
    static std::string dir = [] {
        char tmpl[64];
        std::snprintf(tmpl, sizeof tmpl, "%s", access("/dev/shm", W_OK) == 0 ? "/dev/shm/dffd_fuzz_XXXXXX"
                                                                               : "/tmp/dffd_fuzz_XXXXXX");
        const char* d = mkdtemp(tmpl);
        FUZZ_CHECK(d != nullptr);
        return std::string(d);
    }();
    static bool registered = [] {
        std::atexit([] {
            for (const char* f : {"/rt.obj", "/rt.ply", "/rt_ascii.ply", "/list.txt", "/src1", "/src2", "/src_moved"})
                std::remove((dir + f).c_str());
            rmdir(dir.c_str());
        });
        return true;
    }();
    (void)registered;
    return dir;
}

// Writes m with `write` to the scratch file `file`, reads it back with `parse` and checks that
// the reader accepts the writer's output and gives back the same mesh.
template <class Write>
void check_written(const dffd_io::Mesh& m, const char* file, Write write, MeshParse parse,
                   const dffd_io::ReadOptions& options) {
    const std::string path = scratch_dir() + file;
    std::string err;
    if (!write(path, m, err)) {
        std::fprintf(stderr, "fuzz: the writer refused a mesh the reader accepted: %s\n", err.c_str());
        FUZZ_FAIL("writer refused a parsed mesh");
    }
    dffd_io::FileBytes f;
    FUZZ_CHECK(dffd_io::read_file(path, f, err));
    dffd_io::Mesh back;
    if (!parse_checked(parse, f.chars(), f.size(), path, options, back, err)) {
        std::fprintf(stderr, "fuzz: the reader refused the writer's output: %s\n", err.c_str());
        FUZZ_FAIL("reader refused the writer's output");
    }
    check_same_mesh(back, m);
}

// ReadOptions::keep_source (the attributes a fit keeps): a parse with it succeeds exactly when
// the plain one did (`plain`: its result), with the same geometry. When the file has something to
// keep, writing the mesh back (to a scratch file named with `ext`) must be accepted and read
// back, with its source, to the same mesh; written again, it must give the same bytes (the
// writer is idempotent); and the mesh with its positions moved (each coordinate of magnitude at
// least 2^-100 halved: exact in a float PLY as in a double) must be
// written and read back with those positions, bit for bit.
template <class Write>
void check_kept_source(MeshParse parse, const char* data, size_t size, bool ok_plain, const dffd_io::Mesh& plain,
                       const char* ext, Write write) {
    dffd_io::ReadOptions keep;
    keep.keep_source = true;
    dffd_io::Mesh m;
    std::string err;
    const bool ok = parse_checked(parse, data, size, "fuzz", keep, m, err);
    FUZZ_CHECK(ok == ok_plain);
    if (!ok) return;
    FUZZ_CHECK(same_bits(m.xyz, plain.xyz) && m.tri == plain.tri);
    if (!m.attributes.source) return;
    const std::string p1 = scratch_dir() + "/src1" + ext, p2 = scratch_dir() + "/src2" + ext;
    if (!write(p1, m, err)) {
        std::fprintf(stderr, "fuzz: the writer refused a mesh with its source: %s\n", err.c_str());
        FUZZ_FAIL("writer refused a parsed mesh with its source");
    }
    dffd_io::FileBytes f1;
    FUZZ_CHECK(dffd_io::read_file(p1, f1, err));
    dffd_io::Mesh back;
    if (!parse_checked(parse, f1.chars(), f1.size(), p1, keep, back, err)) {
        std::fprintf(stderr, "fuzz: the reader refused the source writer's output: %s\n", err.c_str());
        FUZZ_FAIL("reader refused the source writer's output");
    }
    FUZZ_CHECK(same_bits(back.xyz, m.xyz) && back.tri == m.tri);
    FUZZ_CHECK(back.attributes.source != nullptr);
    FUZZ_CHECK(write(p2, back, err));
    dffd_io::FileBytes f2;
    FUZZ_CHECK(dffd_io::read_file(p2, f2, err));
    FUZZ_CHECK(f1.size() == f2.size() && std::memcmp(f1.chars(), f2.chars(), f1.size()) == 0);
    dffd_io::Mesh moved = m;
    for (double& v : moved.xyz)
        if (std::fabs(v) >= 0x1p-100) v *= 0.5;  // exact in a float too (no subnormal reached)
    const std::string p3 = scratch_dir() + "/src_moved" + ext;
    FUZZ_CHECK(write(p3, moved, err));
    dffd_io::FileBytes f3;
    FUZZ_CHECK(dffd_io::read_file(p3, f3, err));
    dffd_io::Mesh moved_back;
    FUZZ_CHECK(parse_checked(parse, f3.chars(), f3.size(), p3, keep, moved_back, err));
    FUZZ_CHECK(same_bits(moved_back.xyz, moved.xyz) && moved_back.tri == moved.tri);
    std::remove(p1.c_str());
    std::remove(p2.c_str());
    std::remove(p3.c_str());
}

// A generator: a valid file from the choices, and the mesh the reader must give back for it
// (with the read options `options`).
struct Generated {
    std::string file;
    dffd_io::Mesh mesh;
};

// The generated file must parse, to exactly the generator's mesh.
inline void check_generated(MeshParse parse, const Generated& g, const dffd_io::ReadOptions& options) {
    const Exact bytes(g.file);
    dffd_io::Mesh m;
    std::string err;
    if (!parse_checked(parse, bytes.data(), bytes.size(), "generated", options, m, err)) {
        show_false_failure(g.file, err);
        FUZZ_FAIL("false failure: a valid file refused");
    }
    check_same_mesh(m, g.mesh);
}

// The fan triangulation dffd/io/mesh.h documents: corners c0 .. ck give (c0, c(i-1), ci).
inline void fan(const std::vector<uint32_t>& corners, std::vector<uint32_t>& tri) {
    for (size_t i = 2; i < corners.size(); ++i) {
        tri.push_back(corners[0]);
        tri.push_back(corners[i - 1]);
        tri.push_back(corners[i]);
    }
}

// The parsers of the mesh formats by name, with options (parse_xyz etc. take none).
inline const dffd_io::MeshFormat& format_named(const char* file_name) {
    const dffd_io::MeshFormat* f = dffd_io::mesh_format_for(file_name);
    FUZZ_CHECK(f != nullptr);
    return *f;
}

}  // namespace fuzz

#endif

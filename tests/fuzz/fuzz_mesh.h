// The checks the four mesh-reader targets share: what dffd/io/mesh.h promises about a parse, success
// or failure.
#ifndef DFFD_TESTS_FUZZ_MESH_H
#define DFFD_TESTS_FUZZ_MESH_H

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_check.h"
#include "dffd/io/mesh.h"

namespace fuzz {

using MeshParser = bool (*)(const char*, size_t, const std::string&, dffd_io::Mesh&, std::string&);

// Parses the bytes (never NUL-terminated: libFuzzer and the replay hand over exactly `size`
// bytes, so ASan sees any read past the end) and checks the result.
inline int run_mesh_parser(MeshParser parse, const uint8_t* data, size_t size) {
    static const std::string name = "fuzz";
    dffd_io::Mesh m;
    // A stale mesh in `out` must be replaced, not appended to.
    m.xyz.assign(3, 7.0);
    m.tri.assign(3, 99u);
    std::string err = "stale";
    const bool ok = parse(reinterpret_cast<const char*>(data), size, name, m, err);
    if (!ok) {
        // Failure: a message that starts with the name, and nothing in `out`.
        FUZZ_CHECK(err.size() > name.size() && err.compare(0, name.size(), name) == 0);
        FUZZ_CHECK(m.xyz.empty() && m.tri.empty());
        return 0;
    }
    FUZZ_CHECK(m.xyz.size() % 3 == 0 && m.tri.size() % 3 == 0);
    FUZZ_CHECK(!m.xyz.empty());  // every reader refuses a file without vertices
    for (double v : m.xyz) FUZZ_CHECK(std::isfinite(v));
    const size_t nv = m.vertex_count();
    for (uint32_t i : m.tri) FUZZ_CHECK(i < nv);
    return 0;
}

}  // namespace fuzz

#endif

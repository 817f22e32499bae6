// Links the installed dffd libraries: triangulates the 8 corners of a cube (dffd::core), and
// reads a mesh with the file formats (dffd::io): an OBJ from memory and, when given, the file
// named by the first argument.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "dffd/delaunay.h"
#include "dffd/io/mesh.h"
#include "dffd/version.h"

int main(int argc, char** argv) {
    if (std::strcmp(DFFD_VERSION_STRING, DFFD_PACKAGE_VERSION) != 0) {
        std::printf("dffd/version.h says %s, the package %s\n", DFFD_VERSION_STRING, DFFD_PACKAGE_VERSION);
        return 1;
    }
    const double xyz[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 0, 0, 1, 1, 0, 1, 0, 1, 1, 1, 1, 1};
    dffd_delaunay_limits l;
    dffd_delaunay_limits_default(&l, 8);
    // The size query assumes a DFFD_ARENA_ALIGN-aligned buffer; a vector is only as aligned as
    // malloc (8 bytes on 32-bit ARM), so it gets the slack.
    std::vector<unsigned char> mem(dffd_delaunay_size(&l) + DFFD_ARENA_ALIGN);
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), mem.size());
    dffd_delaunay dt;
    if (dffd_delaunay_init(&dt, &a, &l) != DFFD_OK) return 1;
    const dffd_status s = dffd_delaunay_build(&dt, xyz, 8);
    std::printf("dffd %s: status=%s tets=%u\n", DFFD_VERSION_STRING, dffd_status_str(s), dt.n_finite_tets);
    if (s != DFFD_OK || (dt.n_finite_tets != 5 && dt.n_finite_tets != 6)) return 1;

    const std::string obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n";
    dffd_io::Mesh m;
    std::string err;
    if (!dffd_io::parse_obj(obj.data(), obj.size(), "tetrahedron.obj", m, err) || m.triangle_count() != 4) {
        std::printf("parse_obj: %s\n", err.c_str());
        return 1;
    }
    if (argc > 1) {
        if (!dffd_io::read_mesh(argv[1], m, err)) {
            std::printf("read_mesh: %s\n", err.c_str());
            return 1;
        }
        std::printf("%s: vertices=%zu triangles=%zu\n", argv[1], m.vertex_count(), m.triangle_count());
    }
    return 0;
}

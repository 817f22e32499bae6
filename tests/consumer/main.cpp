// Links the installed dffd library and triangulates the 8 corners of a cube.
#include <cstdio>
#include <vector>

#include "dffd/delaunay.h"

int main() {
    const double xyz[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 0, 0, 1, 1, 0, 1, 0, 1, 1, 1, 1, 1};
    const dffd_delaunay_limits l = dffd_delaunay_default_limits(8);
    // The size query assumes a DFFD_ARENA_ALIGN-aligned buffer; a vector is only as aligned as
    // malloc (8 bytes on 32-bit ARM), so it gets the slack.
    std::vector<unsigned char> mem(dffd_delaunay_size(&l) + DFFD_ARENA_ALIGN);
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), mem.size());
    dffd_delaunay dt;
    if (dffd_delaunay_init(&dt, &a, &l) != DFFD_OK) return 1;
    const dffd_status s = dffd_delaunay_build(&dt, xyz, 8);
    std::printf("status=%s tets=%u\n", dffd_status_str(s), dt.n_finite_tets);
    return s == DFFD_OK && (dt.n_finite_tets == 5 || dt.n_finite_tets == 6) ? 0 : 1;
}

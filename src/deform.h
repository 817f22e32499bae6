// dffd internal: the deformation through a binding's frozen Sibson rows (dffd.h): vertex k moves
// by sum over its row of u_kc D_c, D the control points' displacements. dffd_deform (input units,
// every control) and the fit (normalised displacements of the mesh controls, scaled by the
// model's size) share it, so the fit's model is the deform's, bit for bit.
#ifndef DFFD_DEFORM_H
#define DFFD_DEFORM_H

#include <stdint.h>

#include "dffd/dffd.h"

namespace dffd {

// acc += sum of weight * D[3 c .. 3 c + 2] over the entries of vertex k's row whose control c is
// below `limit` (the others, the box corners for the fit, stay fixed), in the row's order.
inline void add_row(const dffd_binding* b, uint32_t k, const double* D, uint32_t limit, double acc[3]) {
    for (uint32_t e = b->row_start[k]; e < b->row_start[k + 1]; ++e) {
        const uint32_t c = b->col[e];
        if (c >= limit) continue;
        const double w = b->weight[e];
        acc[0] += w * D[3 * (size_t)c];
        acc[1] += w * D[3 * (size_t)c + 1];
        acc[2] += w * D[3 * (size_t)c + 2];
    }
}

// out = rest + scale * (sum of the row), per vertex and coordinate (add_row from zero). A sum that
// is exactly zero leaves the rest coordinate as it is (adding it would turn a -0.0 into +0.0).
void deform_rows(const dffd_binding* b, const double* D, uint32_t limit, double scale, double* out);

}  // namespace dffd

#endif

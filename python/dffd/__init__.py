"""dffd: Dirichlet free-form deformation fits of triangle meshes to noisy 3D data (Ilic & Fua 2002).

numpy in, numpy out: coordinates are float64 arrays of shape (n, 3), triangles integer arrays of
shape (t, 3) (uint32 is used in place; other integer types are converted). A C-contiguous float64
or uint32 input is not copied. The geometry runs with the GIL released.

    import dffd
    V, F = dffd.read_mesh("data/head_cgal.obj")
    CV, CF = dffd.controls(V, F, 60)
    fitted, displacements, report = dffd.fit(V, F, CV, CF, scan_points)

Errors: TypeError for a wrong dtype, ValueError for a wrong shape, an index out of range or a
non-finite value, dffd.Error (a RuntimeError, with .status, .status_name and .message) for a
failure the library reports and for unreadable files.
"""
from ._dffd import (  # noqa: F401
    Binding,
    Error,
    __version__,
    align,
    controls,
    delaunay,
    fit,
    freeze,
    load,
    read_mesh,
    read_points,
    sibson,
    write_mesh,
)

__all__ = [
    "Binding",
    "Error",
    "align",
    "controls",
    "delaunay",
    "fit",
    "freeze",
    "load",
    "read_mesh",
    "read_points",
    "sibson",
    "write_mesh",
]

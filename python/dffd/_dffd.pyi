# Type stubs of the extension dffd._dffd (python/src/module.cpp); the docstrings are there.
from typing import Any, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

Floats = npt.NDArray[np.float64]
Ints = npt.NDArray[np.integer[Any]]

class Error(RuntimeError):
    status: Optional[int]
    status_name: str
    message: str

class Binding:
    @property
    def n_vertices(self) -> int: ...
    @property
    def n_controls(self) -> int: ...
    @property
    def n_mesh_controls(self) -> int: ...
    @property
    def n_levels(self) -> int: ...
    @property
    def controls(self) -> Floats: ...
    def deform(self, D: Floats) -> Floats: ...
    def save(self) -> bytes: ...

def load(data: bytes) -> Binding: ...
def freeze(V: Floats, F: Optional[Ints], C: Floats, box_scale: float = 1.1, corners: bool = True) -> Binding: ...
def delaunay(points: Floats) -> npt.NDArray[np.uint32]: ...
def sibson(controls: Floats, queries: Floats) -> Tuple[Floats, npt.NDArray[np.bool_]]: ...
def controls(V: Floats, F: Ints, n: int, min_angle: float = 15.0) -> Tuple[Floats, npt.NDArray[np.uint32]]: ...
def align(
    V: Floats,
    F: Optional[Ints] = None,
    *,
    points: Optional[Floats] = None,
    landmarks: Optional[Floats] = None,
    observations2d: Optional[Floats] = None,
    cameras: Optional[Floats] = None,
    pp_model: Optional[str] = None,
    pp_target: Optional[str] = None,
    scale: bool = True,
    threads: Optional[int] = None,
) -> Tuple[Floats, Floats, dict]: ...
def fit(
    V: Floats,
    F: Ints,
    CV: Floats,
    CF: Optional[Ints],
    points: Optional[Floats],
    *,
    lam: Union[None, float, str] = None,
    iterations: Union[None, int, Sequence[int]] = None,
    weights: str = "robust",
    levels: Optional[int] = None,
    refine: str = "subdivide",
    observations2d: Optional[Floats] = None,
    cameras: Optional[Floats] = None,
    weight2d: float = 1.0,
    landmarks: Optional[Floats] = None,
    landmark_weight: float = 1.0,
    point_weights: Optional[Floats] = None,
    point_normals: Optional[Floats] = None,
    lambda_final: float = 0.0,
    folds: str = "local",
    threads: Optional[int] = None,
    with_binding: bool = False,
    mask: Optional[Ints] = None,
    binding: Optional[Binding] = None,
    isolated: Optional[float] = None,
    isolated_k: Optional[int] = None,
) -> Tuple[Floats, Floats, dict]: ...
def read_mesh(path: str) -> Tuple[Floats, npt.NDArray[np.uint32]]: ...
def read_points(path: str) -> Floats: ...
def write_mesh(path: str, V: Floats, F: Optional[Ints] = None) -> None: ...

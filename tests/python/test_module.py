# The Python module against the command-line tool (the same bits) and against independent
# properties (linear precision of the Sibson coordinates, orientation of the tetrahedra, a known
# similarity), and its refusals of bad input. Seeds are fixed and named in the messages.
import math
import threading
import time

import numpy as np
import pytest

import dffd


def read_bytes(p):
    with open(p, "rb") as f:
        return f.read()


# ---- files ----------------------------------------------------------------------------------

def test_read_mesh(head_path):
    V, F = dffd.read_mesh(str(head_path))
    assert V.dtype == np.float64 and V.shape == (1487, 3)
    assert F.dtype == np.uint32 and F.shape[1] == 3 and F.max() < 1487


def test_write_mesh_same_bytes_as_cli(tmp_path, scene, cli):
    # deform with no displacement writes the model itself through the CLI's writer
    V, F = dffd.read_mesh(str(scene["head"]))
    cli("freeze", scene["head"], scene["control"], "-o", tmp_path / "b.bind")
    (tmp_path / "zero.txt").write_text("# nothing moves\n")
    for ext in ("obj", "ply"):
        cli("deform", tmp_path / "b.bind", "--displacements", tmp_path / "zero.txt", "-o", tmp_path / f"cli.{ext}")
        dffd.write_mesh(str(tmp_path / f"py.{ext}"), V, F)
        assert read_bytes(tmp_path / f"py.{ext}") == read_bytes(tmp_path / f"cli.{ext}")
    W, G = dffd.read_mesh(str(tmp_path / "py.ply"))
    assert np.array_equal(W, V) and np.array_equal(G, F)
    with pytest.raises(ValueError, match="extension"):
        dffd.write_mesh(str(tmp_path / "x.txt2"), V, F)


def test_read_errors(tmp_path):
    with pytest.raises(dffd.Error) as e:
        dffd.read_mesh(str(tmp_path / "missing.obj"))
    assert "missing.obj" in str(e.value) and e.value.status is None
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nf 1 2 9\n")
    with pytest.raises(dffd.Error, match="bad.obj:3"):
        dffd.read_mesh(str(bad))


# ---- geometry ---------------------------------------------------------------------------------

def test_delaunay_matches_cli_and_is_oriented(tmp_path, cli):
    rng = np.random.default_rng(3)
    P = rng.random((300, 3))
    T = dffd.delaunay(P)
    assert T.dtype == np.uint32 and T.shape[1] == 4
    a, b, c, d = (P[T[:, i]] for i in range(4))
    assert np.all(np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) > 0), "seed 3"
    np.savetxt(tmp_path / "p.xyz", P, fmt="%.17g")
    cli("delaunay", tmp_path / "p.xyz", "-o", tmp_path / "t.txt")
    ref = np.loadtxt(tmp_path / "t.txt", dtype=np.int64)
    assert sorted(map(tuple, ref)) == sorted(map(tuple, T.astype(np.int64))), "seed 3"


def test_sibson_linear_precision():
    rng = np.random.default_rng(5)
    C = rng.random((40, 3))
    Q = np.vstack([0.25 + 0.5 * rng.random((200, 3)), [[5.0, 5.0, 5.0]]])
    W, inside = dffd.sibson(C, Q)
    assert W.shape == (201, 40) and inside.shape == (201,)
    assert not inside[-1] and np.all(W[-1] == 0)
    ins = inside.nonzero()[0]
    assert len(ins) > 150, "seed 5"
    assert np.all(W[ins] >= 0)
    assert np.max(np.abs(W[ins].sum(axis=1) - 1)) < 1e-12, "seed 5"
    assert np.max(np.abs(W[ins] @ C - Q[ins])) < 1e-12, "seed 5: linear precision"


def test_controls_same_as_cli(tmp_path, head_path, cli):
    V, F = dffd.read_mesh(str(head_path))
    CV, CF = dffd.controls(V, F, 60)
    assert CV.shape == (60, 3)
    dffd.write_mesh(str(tmp_path / "py.obj"), CV, CF)
    cli("controls", head_path, "-n", 60, "-o", tmp_path / "cli.obj")
    assert read_bytes(tmp_path / "py.obj") == read_bytes(tmp_path / "cli.obj")


def test_freeze_save_same_as_cli_and_load(tmp_path, scene, cli):
    V, F = dffd.read_mesh(str(scene["head"]))
    CV, CF = dffd.read_mesh(str(scene["control"]))
    B = dffd.freeze(V, F, CV)
    assert (B.n_vertices, B.n_controls, B.n_mesh_controls, B.n_levels) == (1487, 68, 60, 1)
    cli("freeze", scene["head"], scene["control"], "-o", tmp_path / "cli.bind")
    data = B.save()
    assert data == read_bytes(tmp_path / "cli.bind")
    B2 = dffd.load(data)
    assert B2.save() == data
    assert np.array_equal(B.deform(np.zeros((68, 3))), V)
    D = np.zeros((60, 3))
    D[7] = (0.01, 0.02, -0.03)
    assert np.array_equal(B.deform(D), B2.deform(np.vstack([D, np.zeros((8, 3))])))
    with pytest.raises(dffd.Error) as e:
        dffd.load(data[:-5])
    assert e.value.status is not None and e.value.status < 0
    corrupt = bytearray(data)
    corrupt[len(corrupt) // 2] ^= 0x40
    with pytest.raises(dffd.Error, match="corrupt"):
        dffd.load(bytes(corrupt))
    with pytest.raises(ValueError, match="one row per control point"):
        B.deform(np.zeros((5, 3)))


def test_align_landmarks_recovers_a_similarity(head_path):
    V, F = dffd.read_mesh(str(head_path))
    th = 0.3
    R = np.array([[np.cos(th), -np.sin(th), 0], [np.sin(th), np.cos(th), 0], [0, 0, 1]])
    s, t = 1.7, np.array([0.5, -2.0, 3.0])
    idx = np.array([3, 100, 700, 1100, 1400])
    L = np.column_stack([idx, s * V[idx] @ R.T + t])
    moved, M, rep = dffd.align(V, landmarks=L)
    assert rep["mode"] == "landmarks3d"
    assert np.allclose(M[:3, :3], s * R, atol=1e-10) and np.allclose(M[:3, 3], t, atol=1e-10)
    assert np.allclose(moved, s * V @ R.T + t, atol=1e-9)
    _, M2, _ = dffd.align(V, landmarks=L, scale=False)
    assert abs(np.linalg.det(M2[:3, :3]) - 1) < 1e-9


def test_align_points_same_as_cli(tmp_path, head_path, cli):
    cli("synth", head_path, "-o", tmp_path / "scan.xyz", "--truth", tmp_path / "truth.obj", "--points", 3000, "--seed", 4)
    V, F = dffd.read_mesh(str(head_path))
    P = dffd.read_points(str(tmp_path / "scan.xyz"))
    moved, M, rep = dffd.align(V, F, points=P, threads=2)
    cli("align", head_path, "--points", tmp_path / "scan.xyz", "-o", tmp_path / "cli.obj", "--threads", 1)
    dffd.write_mesh(str(tmp_path / "py.obj"), moved, F)
    assert read_bytes(tmp_path / "py.obj") == read_bytes(tmp_path / "cli.obj"), "seed 4"
    assert rep["rms_after"] < rep["rms_before"]


def test_align_pp_same_as_cli(tmp_path, head_path, cli):
    # the bundled head's picks as the model's, the same picks moved by a similarity as the target
    V, F = dffd.read_mesh(str(head_path))
    src = (head_path.parent / "landmarks" / "head_cgal.pp").read_text()
    import re as _re
    th, s, t = 0.2, 1.3, np.array([1.0, 2.0, -0.5])
    R = np.array([[np.cos(th), 0, np.sin(th)], [0, 1, 0], [-np.sin(th), 0, np.cos(th)]])

    def moved(m):
        p = s * R @ np.array([float(m.group(k)) for k in (2, 3, 4)]) + t
        return f'{m.group(1)}x="{p[0]:.17g}" y="{p[1]:.17g}" z="{p[2]:.17g}"'

    tgt = _re.sub(r'(<point [^>]*?)x="([^"]+)" y="([^"]+)" z="([^"]+)"', moved, src)
    assert tgt != src
    (tmp_path / "t.pp").write_text(tgt)
    model_pp = str(head_path.parent / "landmarks" / "head_cgal.pp")
    X, M, rep = dffd.align(V, pp_model=model_pp, pp_target=str(tmp_path / "t.pp"))
    assert rep["mode"] == "pp" and rep["pairs"] >= 3
    cli("align", head_path, "--pp-model", model_pp, "--pp-target", tmp_path / "t.pp", "-o", tmp_path / "cli.obj")
    dffd.write_mesh(str(tmp_path / "py.obj"), X, F)
    assert read_bytes(tmp_path / "py.obj") == read_bytes(tmp_path / "cli.obj")
    with pytest.raises(ValueError, match="go together"):
        dffd.align(V, pp_model=model_pp)
    with pytest.raises(dffd.Error, match="missing.pp"):
        dffd.align(V, pp_model=model_pp, pp_target=str(tmp_path / "missing.pp"))


def test_align_picks(head_path):
    V, F = dffd.read_mesh(str(head_path))
    # a camera looking along +x at the head, and 6 vertices seen through it exactly
    c = V.mean(axis=0)
    K = np.array([[800.0, 0, 400], [0, 800, 300], [0, 0, 1]])
    Rt = np.array([[0, 0, 1.0], [0, -1, 0], [1, 0, 0]])  # det +1, looks along +x
    tvec = -Rt @ (c - np.array([3 * np.ptp(V[:, 0]), 0, 0]))
    P = K @ np.column_stack([Rt, tvec])
    idx = [10, 200, 500, 900, 1300, 1450]
    X = np.column_stack([V[idx], np.ones(6)]) @ P.T
    obs = np.column_stack([idx, np.zeros(6), X[:, 0] / X[:, 2], X[:, 1] / X[:, 2]])
    moved, M, rep = dffd.align(V, observations2d=obs, cameras=P[None])
    assert rep["mode"] == "landmarks2d" and rep["rms_after"] < 1e-6
    assert np.allclose(M, np.eye(4), atol=1e-6)


# ---- the fit: the same bits as dffd fit --------------------------------------------------------

def _disp_file(path):
    rows = [l.split() for l in open(path) if l.strip() and not l.startswith("#")]
    return {int(r[0]): tuple(float(x) for x in r[1:]) for r in rows}


@pytest.mark.parametrize("cli_opts,py_opts", [
    ([], {}),
    (["--levels", "1", "--weights", "exp", "--lambda", "1", "--iterations", "3", "--threads", "1"],
     {"levels": 1, "weights": "exp", "lam": 1.0, "iterations": 3, "threads": 1}),
    (["--iterations", "1,2", "--lambda", "0.3", "--threads", "2"], {"iterations": [1, 2], "lam": 0.3, "threads": 2}),
    (["--isolated", "0"], {"isolated": 0}),
    (["--isolated", "3", "--isolated-k", "4"], {"isolated": 3.0, "isolated_k": 4}),
])
def test_fit_same_bits_as_cli(tmp_path, scene, cli, cli_opts, py_opts):
    cli("fit", scene["head"], scene["control"], scene["scan"], "-o", tmp_path / "cli.obj",
        "--displacements", tmp_path / "cli_disp.txt", *cli_opts)
    V, F = dffd.read_mesh(str(scene["head"]))
    CV, CF = dffd.read_mesh(str(scene["control"]))
    P = dffd.read_points(str(scene["scan"]))
    X, D, rep = dffd.fit(V, F, CV, CF, P, **py_opts)
    dffd.write_mesh(str(tmp_path / "py.obj"), X, F)
    assert read_bytes(tmp_path / "py.obj") == read_bytes(tmp_path / "cli.obj"), f"options {cli_opts}, synth seed 11"
    ref = _disp_file(tmp_path / "cli_disp.txt")
    for i, d in ref.items():
        assert tuple(D[i]) == d, f"control {i}, options {cli_opts}"
    assert rep["final"]["median_distance"] < rep["iterations"][0]["median_distance"]


def test_fit_added_iterations_same_bits_as_cli(tmp_path, scene, cli):
    # A large warp still moves after the last level's iteration: both sides add iterations there
    # (up to 5, DFFD_LEVELS_MORE_ITERATIONS), the same ones.
    cli("synth", scene["head"], "-o", tmp_path / "big.xyz", "--truth", tmp_path / "bigt.obj", "--points", 6000,
        "--warp", 0.08, "--no-misalign")
    cli("controls", scene["head"], "-n", 30, "-o", tmp_path / "c30.obj")
    cli("fit", scene["head"], tmp_path / "c30.obj", tmp_path / "big.xyz", "-o", tmp_path / "cli.obj", "--threads", 1)
    V, F = dffd.read_mesh(str(scene["head"]))
    CV, CF = dffd.read_mesh(str(tmp_path / "c30.obj"))
    P = dffd.read_points(str(tmp_path / "big.xyz"))
    X, _, rep = dffd.fit(V, F, CV, CF, P, threads=1)
    assert 2 <= rep["levels"][1]["iterations"] <= 6, "synth --warp 0.08 --points 6000: the last level adds iterations"
    dffd.write_mesh(str(tmp_path / "py.obj"), X, F)
    assert read_bytes(tmp_path / "py.obj") == read_bytes(tmp_path / "cli.obj")
    _, _, rep31 = dffd.fit(V, F, CV, CF, P, iterations=[3, 1], threads=1)
    assert rep31["levels"][1]["iterations"] == 1


def test_fit_report_and_binding(scene):
    V, F = dffd.read_mesh(str(scene["head"]))
    CV, CF = dffd.read_mesh(str(scene["control"]))
    P = dffd.read_points(str(scene["scan"]))
    T, _ = dffd.read_mesh(str(scene["truth"]))
    X, D, rep = dffd.fit(V, F, CV, CF, P, with_binding=True, threads=1)
    assert rep["format"] == "dffd fit report 2"
    assert rep["lambda"] == 0.5 * math.sqrt(len(P) / 1e4)  # dffd_fit_lambda_default
    assert [l["control_vertices"] for l in rep["levels"]] == [60, rep["levels"][1]["control_vertices"]]
    assert len(rep["iterations"]) == 4 and rep["workers"] == 1  # 3 + 1: dffd_levels_default
    assert all(it["fold_stiffenings"] >= 0 for it in rep["iterations"])
    # Each iteration's motion (the model's RMS movement over its size) is positive, and the last
    # level added no iteration (4 in all), so its last one moved by at most more_min_motion.
    assert all(it["motion"] > 0.0 for it in rep["iterations"])
    assert rep["iterations"][-1]["motion"] <= 0.004
    # synth's outliers (20%, in the box): many are isolated and left out; none with isolated=0.
    assert 0.05 * len(P) < rep["isolated"] < 0.2 * len(P)
    assert dffd.fit(V, F, CV, CF, P, isolated=0, levels=1, iterations=1, threads=1)[2]["isolated"] == 0
    with pytest.raises(ValueError, match="isolated must be 0"):
        dffd.fit(V, F, CV, CF, P, isolated=0.5)
    with pytest.raises(ValueError, match="isolated_k must be an integer in 1..32"):
        dffd.fit(V, F, CV, CF, P, isolated_k=0)
    with pytest.raises(ValueError, match="folds must be 'local', 'stiffen', 'halve' or 'allow'"):
        dffd.fit(V, F, CV, CF, P, folds="never")
    X2, _, _ = dffd.fit(V, F, CV, CF, P, folds="allow", levels=1, iterations=1, threads=1)
    assert X2.shape == X.shape and np.isfinite(X2).all()
    B = rep["binding"]
    assert B.n_levels == 2 and D.shape == (B.n_controls, 3)
    Y = B.deform(D)
    assert np.max(np.abs(Y - X)) < 1e-12 * np.ptp(V)
    before = np.sqrt(((V - T) ** 2).sum(axis=1).mean())
    after = np.sqrt(((X - T) ** 2).sum(axis=1).mean())
    assert after < 0.7 * before, f"synth seed 11: rms to the truth {before} -> {after}"


def test_fit_binding_and_mask_same_as_cli(tmp_path, scene, cli):
    V, F = dffd.read_mesh(str(scene["head"]))
    CV, CF = dffd.read_mesh(str(scene["control"]))
    P = dffd.read_points(str(scene["scan"]))
    B = dffd.freeze(V, F, CV)
    X, _, _ = dffd.fit(V, F, CV, CF, P, binding=B, threads=1)
    cli("freeze", scene["head"], scene["control"], "-o", tmp_path / "b.bind")
    cli("fit", scene["head"], scene["control"], scene["scan"], "--binding", tmp_path / "b.bind", "-o", tmp_path / "cli.obj")
    dffd.write_mesh(str(tmp_path / "py.obj"), X, F)
    assert read_bytes(tmp_path / "py.obj") == read_bytes(tmp_path / "cli.obj")
    masked = np.arange(0, len(F), 3)
    np.savetxt(tmp_path / "mask.txt", masked, fmt="%d")
    Xm, _, _ = dffd.fit(V, F, CV, CF, P, mask=masked, threads=1)
    cli("fit", scene["head"], scene["control"], scene["scan"], "--mask", tmp_path / "mask.txt", "-o", tmp_path / "clim.obj")
    dffd.write_mesh(str(tmp_path / "pym.obj"), Xm, F)
    assert read_bytes(tmp_path / "pym.obj") == read_bytes(tmp_path / "clim.obj")
    assert not np.array_equal(Xm, X)
    with pytest.raises(ValueError, match="masked out"):
        dffd.fit(V, F, CV, CF, P, mask=np.arange(len(F)))
    with pytest.raises(ValueError, match="one level"):
        dffd.fit(V, F, CV, CF, P, binding=B, levels=2)
    with pytest.raises(dffd.Error, match="another model"):
        dffd.fit(V + 1.0, F, CV, CF, P, binding=B)


def test_fit_non_contiguous_and_int_faces_same_result(scene):
    V, F = dffd.read_mesh(str(scene["head"]))
    CV, CF = dffd.read_mesh(str(scene["control"]))
    P = dffd.read_points(str(scene["scan"]))
    X, _, _ = dffd.fit(V, F, CV, CF, P, threads=1, levels=1)
    Vf = np.asfortranarray(V)
    Pw = np.zeros((P.shape[0], 6))
    Pw[:, ::2] = P
    X2, _, _ = dffd.fit(Vf, F.astype(np.int64), CV, CF.astype(np.int32), Pw[:, ::2], threads=1, levels=1)
    assert np.array_equal(X, X2)


def test_fit_with_landmarks_and_2d(scene):
    V, F = dffd.read_mesh(str(scene["head"]))
    CV, CF = dffd.read_mesh(str(scene["control"]))
    P = dffd.read_points(str(scene["scan"]))
    L = np.column_stack([[5, 600], V[[5, 600]] + 0.01])
    X, _, rep = dffd.fit(V, F, CV, CF, P, landmarks=L, threads=1)
    assert rep["landmarks"] == 2 and np.isfinite(rep["final"]["landmark_rms"])
    K = np.array([[800.0, 0, 400], [0, 800, 300], [0, 0, 1]])
    c = V.mean(axis=0)
    Rt = np.array([[0, 0, 1.0], [0, -1, 0], [1, 0, 0]])  # det +1, looks along +x
    cam = K @ np.column_stack([Rt, -Rt @ (c - np.array([3 * np.ptp(V[:, 0]), 0, 0]))])
    idx = [10, 200, 500, 900]
    Xh = np.column_stack([V[idx], np.ones(4)]) @ cam.T
    obs = np.column_stack([idx, np.zeros(4), Xh[:, 0] / Xh[:, 2] + 1, Xh[:, 1] / Xh[:, 2]])
    X2, _, rep2 = dffd.fit(V, F, CV, CF, P, observations2d=obs, cameras=cam.reshape(1, 3, 4), threads=1)
    assert rep2["observations2d"] == 4 and np.all(np.isfinite(X2))


def test_fit_releases_the_gil(scene):
    # A second thread notes the time whenever it runs Python. With the GIL held through a fit it
    # could not run while the fit is in C: some of its notes must fall well inside a fit (2 ms
    # from either end; a fit here takes tens of milliseconds).
    V, F = dffd.read_mesh(str(scene["head"]))
    CV, CF = dffd.read_mesh(str(scene["control"]))
    P = dffd.read_points(str(scene["scan"]))
    notes, done = [], threading.Event()

    def watcher():
        while not done.is_set():
            notes.append(time.perf_counter())
            time.sleep(0.0002)

    t = threading.Thread(target=watcher)
    t.start()
    spans = []
    try:
        for _ in range(5):
            t0 = time.perf_counter()
            dffd.fit(V, F, CV, CF, P, threads=1, iterations=[4, 2])
            spans.append((t0 + 0.002, time.perf_counter() - 0.002))
    finally:
        done.set()
        t.join()
    inside = sum(1 for x in notes for a, b in spans if a < x < b)
    assert inside > 0, f"no Python ran during 5 fits ({[round(b - a, 4) for a, b in spans]} s each)"


# ---- bad input: a clear exception, never a crash ------------------------------------------------

@pytest.fixture(scope="module")
def small(head_path):
    V, F = dffd.read_mesh(str(head_path))
    CV, CF = dffd.controls(V, F, 30)
    rng = np.random.default_rng(9)
    P = V[rng.choice(len(V), 500, replace=False)] + 0.001
    return V, F, CV, CF, P


def test_bad_dtype(small):
    V, F, CV, CF, P = small
    with pytest.raises(TypeError, match="V must be a float64 array"):
        dffd.fit(V.astype(np.float32), F, CV, CF, P)
    with pytest.raises(TypeError, match="float64"):
        dffd.fit(V.astype(np.int64), F, CV, CF, P)
    with pytest.raises(TypeError, match="F must be an integer array"):
        dffd.fit(V, F.astype(np.float64), CV, CF, P)
    with pytest.raises(TypeError):
        dffd.delaunay("not points")
    with pytest.raises(TypeError, match="None"):
        dffd.sibson(None, P)


def test_bad_shape(small):
    V, F, CV, CF, P = small
    with pytest.raises(ValueError, match=r"V must have shape \(n, 3\), not \(1487, 2\)"):
        dffd.fit(V[:, :2], F, CV, CF, P)
    with pytest.raises(ValueError, match="shape"):
        dffd.fit(V, F[:, :2], CV, CF, P)
    with pytest.raises(ValueError, match="shape"):
        dffd.fit(V, F, CV, CF, P.ravel())
    with pytest.raises(ValueError, match="empty"):
        dffd.delaunay(np.zeros((0, 3)))
    with pytest.raises(ValueError, match="point_weights has 3 values"):
        dffd.fit(V, F, CV, CF, P, point_weights=np.ones(3))


def test_bad_values(small):
    V, F, CV, CF, P = small
    Pn = P.copy()
    Pn[17, 1] = np.nan
    with pytest.raises(ValueError, match=r"points\[17\] is not finite"):
        dffd.fit(V, F, CV, CF, Pn)
    Vi = V.copy()
    Vi[3, 0] = np.inf
    with pytest.raises(ValueError, match=r"V\[3\] is not finite"):
        dffd.freeze(Vi, F, CV)
    Fb = F.astype(np.int64)
    Fb[5, 2] = 99999
    with pytest.raises(ValueError, match=r"F\[5\] holds the index 99999"):
        dffd.fit(V, Fb, CV, CF, P)
    Fb[5, 2] = -1
    with pytest.raises(ValueError, match="holds the index -1"):
        dffd.fit(V, Fb, CV, CF, P)
    with pytest.raises(ValueError, match="weights must be"):
        dffd.fit(V, F, CV, CF, P, weights="huber")
    with pytest.raises(ValueError, match="lam must be"):
        dffd.fit(V, F, CV, CF, P, lam=-1.0)
    with pytest.raises(ValueError, match="iterations"):
        dffd.fit(V, F, CV, CF, P, iterations=100)
    with pytest.raises(ValueError, match="go together"):
        dffd.fit(V, F, CV, CF, P, observations2d=np.zeros((4, 4)))
    with pytest.raises(ValueError, match="camera"):
        dffd.fit(V, F, CV, CF, P, observations2d=np.array([[0, 3, 1.0, 1.0]]), cameras=np.eye(3, 4)[None])
    with pytest.raises(ValueError, match="threads"):
        dffd.fit(V, F, CV, CF, P, threads=0)
    with pytest.raises(ValueError, match="n must be"):
        dffd.controls(V, F, 2)


def test_failing_status_raises_error(small):
    V, F, CV, CF, P = small
    # every model vertex at one place: the fit has no size
    with pytest.raises(dffd.Error) as e:
        dffd.fit(np.zeros_like(V), F, CV, CF, P)
    assert e.value.status_name == "degenerate input" and "same place" in str(e.value)
    assert isinstance(e.value, RuntimeError)
    # four coplanar points: no tetrahedron
    with pytest.raises(dffd.Error, match="affinely independent"):
        dffd.delaunay(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0]]))
    # too many levels for a 30-vertex control mesh of a small model
    with pytest.raises(dffd.Error, match="levels"):
        dffd.fit(V, F, CV, CF, P, levels=4)
    # control points without corners that do not enclose the model
    with pytest.raises(dffd.Error) as e:
        dffd.freeze(V, F, CV, corners=False)
    assert e.value.status < 0

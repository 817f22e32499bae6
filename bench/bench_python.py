#!/usr/bin/env python3
"""The Python module's overhead on the fit: the same fit of 10^4 observations through dffd.fit and
through the C API's one call (bench_fit_simple, dffd_fit_simple) on the same inputs, alternating
fit by fit in one run; the medians of the repeats and their ratio, as CSV on stdout
(python_overhead.csv, which bench_report puts into summary.md). Nothing is asserted about time.

    PYTHONPATH=build/python python3 bench/bench_python.py --build build [--quick]

The inputs: the bundled head, a 60-vertex control mesh (dffd controls), the first 10^4 points of
`dffd synth --points 30000 --no-misalign --seed 1`; one thread. Two settings: dffd fit's defaults
and the paper's (one level, exp weights, lambda 1, 3 iterations; Fig. 6(b)). The fitted vertices
must hash the same on both sides (checked: the run fails otherwise).
"""
import argparse
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import dffd

ROOT = pathlib.Path(__file__).resolve().parents[1]


def fnv1a(data: bytes) -> str:
    h = 1469598103934665603
    for b in data:
        h = ((h ^ b) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return "%016x" % h


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", required=True)
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    build = pathlib.Path(a.build)
    cli, cbench = build / "dffd", build / "bench" / "bench_fit_simple"
    repeats = 6 if a.quick else 61
    head = ROOT / "data" / "head_cgal.obj"
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        subprocess.run([str(cli), "synth", str(head), "-o", str(tmp / "all.xyz"), "--truth", str(tmp / "truth.obj"),
                        "--points", "30000", "--no-misalign", "--seed", "1"], check=True, capture_output=True)
        P = dffd.read_points(str(tmp / "all.xyz"))[:10000].copy()
        np.savetxt(tmp / "scan.xyz", P, fmt="%.17g")
        P = dffd.read_points(str(tmp / "scan.xyz"))
        subprocess.run([str(cli), "controls", str(head), "-n", "60", "-o", str(tmp / "c60.obj")], check=True)
        V, F = dffd.read_mesh(str(head))
        CV, CF = dffd.read_mesh(str(tmp / "c60.obj"))
        header = subprocess.run([str(cbench), "--header"], check=True, capture_output=True, text=True).stdout.strip()
        print(header)
        print(f"# inputs: {head.name} ({len(V)} vertices), 60 controls (+ 8 corners), {len(P)} observations (dffd synth "
              f"--points 30000 --no-misalign --seed 1, the first 10^4); 1 thread; {repeats} repeats, "
              f"C API and Python alternating fit by fit (in one process each); python {sys.version.split()[0]}, numpy {np.__version__}")
        print("impl,config,observations,repeats,median_ms,min_ms,max_ms,overhead_vs_c,overhead_min_vs_c")
        configs = {
            "default": {},
            "paper": {"levels": 1, "weights": "exp", "lam": 1.0, "iterations": 3},
        }
        rows = []
        for name, kw in configs.items():
            # The C side serves one fit per line; the two sides alternate fit by fit (which goes
            # first alternates too), so that both see the same load of a shared machine.
            server = subprocess.Popen([str(cbench), str(head), str(tmp / "c60.obj"), str(tmp / "scan.xyz"), "--config",
                                       name, "--threads", "1", "--serve"],
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)

            def c_fit():
                server.stdin.write("go\n")
                server.stdin.flush()
                line = server.stdout.readline()
                if not line.startswith("seconds "):
                    sys.exit(f"bench_python: bench_fit_simple said {line!r}")
                return float(line.split()[1])

            def py_fit():
                t0 = time.perf_counter()
                out = dffd.fit(V, F, CV, CF, P, threads=1, **kw)
                return time.perf_counter() - t0, out[0]

            c_times, py_times = [], []
            py_fit()  # warm, untimed (as the C side's first run)
            for i in range(repeats):
                if i % 2:
                    c_times.append(c_fit())
                    t, X = py_fit()
                else:
                    t, X = py_fit()
                    c_times.append(c_fit())
                py_times.append(t)
            server.stdin.close()
            rest = server.stdout.read().split("\n")
            server.wait()
            c_hash = [l.split()[1] for l in rest if l.startswith("vertices_hash ")][0]
            py_hash = fnv1a(np.ascontiguousarray(X).tobytes())
            if py_hash != c_hash:
                sys.exit(f"bench_python: {name}: the fitted vertices differ between Python ({py_hash}) and the C API "
                         f"({c_hash})")
            mc, mp = statistics.median(c_times), statistics.median(py_times)
            for impl, ts, m in (("c", c_times, mc), ("python", py_times, mp)):
                over = "," if impl == "c" else "%.4f,%.4f" % (mp / mc - 1, min(py_times) / min(c_times) - 1)
                print(f"{impl},{name},{len(P)},{len(ts)},{1e3 * m:.3f},{1e3 * min(ts):.3f},{1e3 * max(ts):.3f},{over}")
            print(f"bench_python: {name}: C API {1e3 * mc:.2f} ms, Python {1e3 * mp:.2f} ms, ratio {mp / mc:.4f} "
                  f"({100 * (mp / mc - 1):+.1f}%; minima {1e3 * min(c_times):.2f} and {1e3 * min(py_times):.2f} ms, "
                  f"{100 * (min(py_times) / min(c_times) - 1):+.1f}%)", file=sys.stderr)


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""The demo (tools/demo.sh) through the Python module: a synthetic scan of the bundled head
(made by `dffd synth`, with a known truth), a robust ICP of the head to it, an automatic control
mesh of 60 vertices, the fit with dffd's defaults, the vertex error to the truth before and after,
and a render of the fit by `dffd render`.

    PYTHONPATH=build/python python3 examples/fit_demo.py --dffd build/dffd --out out/python

Exits 1 when the fit does not cut the vertex error to the truth by at least 10% (it cuts it by 40%
now: 0.338 to 0.203, over the whole head, whose back the scan does not see. The paper's method
gives 0.252 here; the defaults before the isolated points were left out 0.298: the outliers
around the back pulled it).
"""
import argparse
import pathlib
import subprocess
import sys

import numpy as np

import dffd

ROOT = pathlib.Path(__file__).resolve().parents[1]


def rms(a, b):
    return float(np.sqrt(((a - b) ** 2).sum(axis=1).mean()))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dffd", required=True, help="the command-line tool (for synth and render)")
    ap.add_argument("--out", default="out/python", help="output directory")
    a = ap.parse_args()
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    head = ROOT / "data" / "head_cgal.obj"
    subprocess.run([a.dffd, "synth", str(head), "-o", str(out / "scan.xyz"), "--truth", str(out / "truth.obj")],
                   check=True, capture_output=True)

    V, F = dffd.read_mesh(str(head))
    scan = dffd.read_points(str(out / "scan.xyz"))
    truth, _ = dffd.read_mesh(str(out / "truth.obj"))
    aligned, matrix, rep = dffd.align(V, F, points=scan)            # robust ICP, with scale
    CV, CF = dffd.controls(aligned, F, 60)                          # automatic control mesh
    fitted, displacements, report = dffd.fit(aligned, F, CV, CF, scan)  # dffd fit's defaults
    dffd.write_mesh(str(out / "head_fitted.obj"), fitted, F)
    subprocess.run([a.dffd, "render", str(out / "head_fitted.obj"), "-o", str(out / "render_fitted.png")], check=True)

    before, after = rms(aligned, truth), rms(fitted, truth)
    print(f"scan: {len(scan)} points; align: scale {rep['scale']:.4f}, rms {rep['rms_before']:.4g} -> "
          f"{rep['rms_after']:.4g}")
    print(f"fit: levels {[l['control_vertices'] for l in report['levels']]}, lambda {report['lambda']:.4g}, "
          f"median distance {report['iterations'][0]['median_distance']:.4g} -> "
          f"{report['final']['median_distance']:.4g}, {report['fit_s']:.3f} s")
    print(f"rms vertex error to the truth: after align {before:.4f}, after fit {after:.4f}")
    print(f"wrote {out / 'head_fitted.obj'} and {out / 'render_fitted.png'}")
    return 0 if after < 0.9 * before else 1


if __name__ == "__main__":
    sys.exit(main())

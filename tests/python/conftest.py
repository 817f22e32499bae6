# Fixtures of the Python suite: the command-line tool under test (DFFD_CLI, set by ctest), the
# bundled head, and a synthetic scan with its truth and a 60-vertex control mesh made by the CLI.
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def run_cli(*args):
    cli = os.environ.get("DFFD_CLI")
    if not cli:
        pytest.fail("DFFD_CLI is not set: the suite compares the module with the command-line tool "
                    "(ctest sets it; by hand: DFFD_CLI=build/dffd PYTHONPATH=build/python python3 -m pytest tests/python)")
    r = subprocess.run([cli, *map(str, args)], capture_output=True, text=True)
    if r.returncode != 0:
        raise AssertionError(f"dffd {' '.join(map(str, args))} failed ({r.returncode}): {r.stderr}")
    return r


@pytest.fixture(scope="session")
def cli():
    return run_cli


@pytest.fixture(scope="session")
def head_path():
    return ROOT / "data" / "head_cgal.obj"


@pytest.fixture(scope="session")
def scene(tmp_path_factory, head_path):
    """synth --points 5000 --no-misalign --seed 11, controls -n 60: paths of head, scan, truth, control."""
    d = tmp_path_factory.mktemp("scene")
    run_cli("synth", head_path, "-o", d / "scan.xyz", "--truth", d / "truth.obj", "--points", 5000,
            "--no-misalign", "--seed", 11)
    run_cli("controls", head_path, "-n", 60, "-o", d / "c60.obj")
    return {"dir": d, "head": head_path, "scan": d / "scan.xyz", "truth": d / "truth.obj", "control": d / "c60.obj"}

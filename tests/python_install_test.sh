#!/usr/bin/env bash
# The CMake install of the Python module: installs this build into a scratch prefix, then
# imports dffd from <prefix>/<DFFD_PYTHON_INSTALL_DIR> (and not from the build tree) and fits a
# small problem. Arguments: the build directory, the Python interpreter, the install dir.
set -euo pipefail
build=$1
python=$2
site=$3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
case $site in
    /*) echo "python_install_test: not run: DFFD_PYTHON_INSTALL_DIR is absolute ($site), the test would install there" >&2
        exit 0 ;;
esac
cmake --install "$build" --prefix "$tmp/prefix" --component python >/dev/null
dir=$tmp/prefix/$site
[ -f "$dir/dffd/__init__.py" ] || { echo "python_install_test: nothing installed in $dir/dffd" >&2; exit 1; }
cd "$tmp"
PYTHONPATH=$dir PYTHONDONTWRITEBYTECODE=1 "$python" - "$dir" <<'PY'
import sys
import numpy as np
import dffd
assert dffd.__file__.startswith(sys.argv[1]), dffd.__file__
T = dffd.delaunay(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0], [1, 1, 1]]))
print("python_install_test: dffd", dffd.__version__, "from", dffd.__file__, "tets", len(T))
PY

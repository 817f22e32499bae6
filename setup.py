# pip install --no-build-isolation .   (Debian's setuptools and pybind11-dev; nothing downloaded)
#
# Builds the extension dffd._dffd with the project's CMake (the libraries and python/, no tests,
# benchmarks or CLI) for the interpreter running pip, and packages it with python/dffd.
import os
import pathlib
import re
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = pathlib.Path(__file__).resolve().parent


def version():
    m = re.search(r"project\(dffd VERSION ([0-9.]+)", (ROOT / "CMakeLists.txt").read_text())
    return m.group(1)


class CMakeExtension(Extension):
    def __init__(self, name):
        super().__init__(name, sources=[])


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        target = pathlib.Path(self.get_ext_fullpath(ext.name)).resolve()
        work = pathlib.Path(self.build_temp).resolve() / "cmake"
        jobs = os.environ.get("DFFD_BUILD_JOBS", str(min(os.cpu_count() or 1, 2)))
        subprocess.run(["cmake", "-S", str(ROOT), "-B", str(work), "-DCMAKE_BUILD_TYPE=Release",
                        "-DDFFD_BUILD_TESTS=OFF", "-DDFFD_BUILD_BENCH=OFF", "-DDFFD_BUILD_CLI=OFF",
                        "-DDFFD_PYTHON=ON", f"-DPython3_EXECUTABLE={sys.executable}"], check=True)
        subprocess.run(["cmake", "--build", str(work), "--target", "dffd_python", "-j", jobs], check=True)
        built = sorted((work / "python" / "dffd").glob("_dffd*.so"))
        if not built:
            raise RuntimeError(f"dffd: the CMake build made no extension in {work / 'python' / 'dffd'}")
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(built[0], target)


setup(
    name="dffd",
    version=version(),
    description="Dirichlet free-form deformation fits of triangle meshes to noisy 3D data (numpy interface)",
    long_description=(ROOT / "README.md").read_text(encoding="utf-8").split("\n## ", 1)[0],
    long_description_content_type="text/markdown",
    license="BSD-3-Clause",
    python_requires=">=3.8",
    install_requires=["numpy"],
    packages=["dffd"],
    package_dir={"": "python"},
    package_data={"dffd": ["_dffd.pyi", "py.typed"]},
    ext_modules=[CMakeExtension("dffd._dffd")],
    cmdclass={"build_ext": CMakeBuild},
    zip_safe=False,
)

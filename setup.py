"""Builds the Python binding with the project's CMake (python/CMakeLists.txt): configures a
build tree under build-python/, builds the extension target atdrive_python and takes the
package the build tree holds (build-python/python/atdrive/). Used by
`pip install --no-build-isolation .`; `cmake --install` is the other way (docs/python.md)."""
import os
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

HERE = os.path.dirname(os.path.abspath(__file__))
# setuptools' own build files go under build-python/ too, never into the CMake tree build/.
STAGE = os.path.join(HERE, "build-python", "setuptools")
os.makedirs(STAGE, exist_ok=True)


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        build = os.environ.get("ATD_PYTHON_BUILD_DIR", os.path.join(HERE, "build-python"))
        jobs = str(os.cpu_count() or 1)
        subprocess.check_call(["cmake", "-S", HERE, "-B", build, "-DCMAKE_BUILD_TYPE=Release",
                               "-DATD_PYTHON=ON", "-DATD_BUILD_TESTS=OFF",
                               "-DPython3_EXECUTABLE=" + sys.executable])
        subprocess.check_call(["cmake", "--build", build, "--target", "atdrive_python",
                               "-j", jobs])
        src = os.path.join(build, "python", "atdrive")
        dst = os.path.dirname(os.path.abspath(self.get_ext_fullpath(ext.name)))
        os.makedirs(dst, exist_ok=True)
        for f in os.listdir(src):
            if f.endswith((".so", ".py", ".pyi")) or f == "py.typed":
                shutil.copy2(os.path.join(src, f), os.path.join(dst, f))


setup(
    packages=["atdrive"],
    package_dir={"": "python"},
    package_data={"atdrive": ["*.pyi", "py.typed"]},
    ext_modules=[Extension("atdrive._atdrive", sources=[])],
    cmdclass={"build_ext": CMakeBuild},
    options={"build": {"build_base": STAGE}, "egg_info": {"egg_base": STAGE}},
)

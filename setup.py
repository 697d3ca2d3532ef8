"""Build of the compiled controller core ``controller._core`` (everything else is declared in pyproject.toml).

The extension is a CMake project (CMakeLists.txt: nanobind, Pinocchio's headers from the ``pin`` wheel, OSQP's C
sources from the ``osqp`` wheel). It is optional: when it cannot be built (no C++ compiler, no CMake, a wheel's
headers missing) the install still succeeds with a warning and the controller runs its Python backend
(``controller.native.BACKEND`` says which backend runs). ``VKC_GYM_NO_CORE=1`` skips the build on purpose.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).resolve().parent


class CMakeExtension(Extension):
    def __init__(self, name: str):
        super().__init__(name, sources=[])


class CMakeBuild(build_ext):
    def build_extensions(self) -> None:
        super().build_extensions()
        # an extension that was not built is dropped, so that the copy into the source tree (editable and --inplace
        # installs) and the list of outputs skip it instead of failing the install
        self.extensions = [e for e in self.extensions if Path(self.get_ext_fullpath(e.name)).exists()]

    def build_extension(self, ext: Extension) -> None:
        target = Path(self.get_ext_fullpath(ext.name)).resolve()
        if os.environ.get("VKC_GYM_NO_CORE"):
            print("vkc-gym: VKC_GYM_NO_CORE is set, the compiled controller core is not built", file=sys.stderr)
            return
        try:
            self._cmake(target)
        except (OSError, subprocess.CalledProcessError, RuntimeError) as exc:
            print(
                f"vkc-gym: WARNING the compiled controller core was not built ({exc}); the controller runs its"
                " Python backend. Install g++ and cmake (make sysdeps) and reinstall for the compiled one.",
                file=sys.stderr,
            )

    def _cmake(self, target: Path) -> None:
        cmake = shutil.which("cmake")
        if cmake is None:
            raise RuntimeError("cmake not found")
        build = Path(self.build_temp).resolve() / "vkc_core"
        build.mkdir(parents=True, exist_ok=True)
        target.unlink(missing_ok=True)
        configure = [
            cmake,
            "-S",
            str(ROOT),
            "-B",
            str(build),
            "-DCMAKE_BUILD_TYPE=Release",
            f"-DPython_EXECUTABLE={sys.executable}",
            f"-DVKC_CORE_OUTPUT_DIR={target.parent}",
        ]
        subprocess.run(configure, check=True)
        subprocess.run(
            [cmake, "--build", str(build), "--parallel", os.environ.get("VKC_GYM_BUILD_JOBS", "2")], check=True
        )
        if not target.exists():
            raise RuntimeError("CMake skipped the extension (see its warning above)")


setup(ext_modules=[CMakeExtension("controller._core")], cmdclass={"build_ext": CMakeBuild})

"""Build of the compiled controller core ``controller._core`` (everything else is declared in pyproject.toml).

The extension is a CMake project (CMakeLists.txt: nanobind, Pinocchio's headers from the ``pin`` wheel, OSQP's C
sources from the ``osqp`` wheel). It is optional: when it cannot be built (no C++ compiler, no CMake, a wheel's
headers missing) the install still succeeds with a warning and the controller runs its Python backend
(``controller.native.BACKEND`` says which backend runs). ``VKC_GYM_NO_CORE=1`` skips the build on purpose.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).resolve().parent
#: beside the extension: whether this installation built it and, if not, why and what fixes it
#: (read by ``python -m controller.native`` and the controller's runtime warning)
RECORD_NAME = "_core_build.json"
REINSTALL = "pip install --force-reinstall --no-deps <the vkc-gym source or sdist> (make install in a checkout)"


class CoreBuildError(RuntimeError):
    """The core cannot be built here: ``cause`` in plain words, ``fix`` the command that fixes it."""

    def __init__(self, cause: str, fix: str):
        super().__init__(cause)
        self.cause, self.fix = cause, fix


class CMakeExtension(Extension):
    def __init__(self, name: str):
        super().__init__(name, sources=[])


def build_key() -> str:
    """What a CMake cache depends on besides the sources: this interpreter and the paths it imports the build's
    wheels (pin, osqp, nanobind) from. pip's isolated builds import them from a new temporary folder each time, so
    each gets a build folder of its own instead of a cache that points into a deleted environment."""
    parts = [sys.executable, sys.prefix, sysconfig.get_path("purelib"), sysconfig.get_path("platlib"), *sys.path]
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()[:16]


class CMakeBuild(build_ext):
    def build_extensions(self) -> None:
        super().build_extensions()
        # an extension that was not built is dropped, so that the copy into the source tree (editable and --inplace
        # installs) and the list of outputs skip it instead of failing the install
        self.extensions = [e for e in self.extensions if Path(self.get_ext_fullpath(e.name)).exists()]

    def build_extension(self, ext: Extension) -> None:
        target = Path(self.get_ext_fullpath(ext.name)).resolve()
        target.parent.mkdir(parents=True, exist_ok=True)
        if os.environ.get("VKC_GYM_NO_CORE"):
            target.unlink(missing_ok=True)
            self._record(
                target, False, "VKC_GYM_NO_CORE was set at install", f"unset VKC_GYM_NO_CORE, then {REINSTALL}"
            )
            print("vkc-gym: VKC_GYM_NO_CORE is set, the compiled controller core is not built", file=sys.stderr)
            return
        try:
            self._cmake(target)
        except CoreBuildError as exc:
            self._give_up(target, exc.cause, exc.fix)
        except (OSError, subprocess.CalledProcessError) as exc:
            self._give_up(
                target, f"the build failed ({exc}; run pip install -v to see the compiler's output)", REINSTALL
            )
        else:
            self._record(target, True, "", "")

    def _give_up(self, target: Path, cause: str, fix: str) -> None:
        target.unlink(missing_ok=True)
        self._record(target, False, cause, fix)
        print(
            f"vkc-gym: WARNING the compiled controller core was not built: {cause}. The controller runs its Python"
            f" backend (about 5x slower per tick). Fix: {fix}",
            file=sys.stderr,
        )

    def _record(self, target: Path, built: bool, cause: str, fix: str) -> None:
        """Write the build record beside the extension; an editable install imports the package from the source
        tree, so there it goes beside the source too (setuptools copies only the extension itself there)."""
        text = json.dumps({"built": built, "cause": cause, "fix": fix, "python": sys.executable}, indent=1) + "\n"
        places = {target.with_name(RECORD_NAME)}
        if getattr(self, "editable_mode", False):
            places.add(ROOT / "controller" / RECORD_NAME)
        for path in places:
            path.write_text(text)

    def _cmake(self, target: Path) -> None:
        cmake = shutil.which("cmake")
        if cmake is None:
            raise CoreBuildError("cmake was not found", f"apt-get install cmake (or make sysdeps), then {REINSTALL}")
        if shutil.which(os.environ.get("CXX", "c++")) is None and shutil.which("g++") is None:
            raise CoreBuildError(
                "no C++ compiler was found", f"apt-get install g++ (or make sysdeps), then {REINSTALL}"
            )
        base = Path(self.build_temp).resolve()
        build = base / f"vkc_core-{build_key()}"
        _prune_stale_builds(base, keep=build)
        build.mkdir(parents=True, exist_ok=True)
        # the paths that exist now: a later build prunes this folder once one of them (its environment) is gone
        live = [p for p in sys.path if p and Path(p).exists()]
        (build / "vkc_build_key.json").write_text(json.dumps({"paths": live, "python": sys.executable}))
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
        out = subprocess.run(configure, check=True, capture_output=True, text=True)
        sys.stderr.write(out.stdout[-4000:] + out.stderr[-4000:])
        missing = [line for line in out.stderr.splitlines() if "vkc-gym:" in line]
        subprocess.run(
            [cmake, "--build", str(build), "--parallel", os.environ.get("VKC_GYM_BUILD_JOBS", "2")], check=True
        )
        if not target.exists():
            why = " ".join(missing).strip() or "CMake skipped the extension (see its warning in pip install -v)"
            raise CoreBuildError(why, f"pip install cmeel-eigen cmeel-urdfdom-headers nanobind, then {REINSTALL}")


def _prune_stale_builds(base: Path, keep: Path) -> None:
    """Remove build folders whose environment is gone (a finished pip isolated build's temporary folder)."""
    if not base.is_dir():
        return
    for d in base.glob("vkc_core*"):
        if d == keep or not d.is_dir():
            continue
        try:
            paths = json.loads((d / "vkc_build_key.json").read_text())["paths"]
        except (OSError, ValueError, KeyError, TypeError):
            paths = None  # a folder from before the key (the stale-cache bug): always safe to drop
        if paths is None or any(p and not Path(p).exists() for p in paths):
            shutil.rmtree(d, ignore_errors=True)


setup(ext_modules=[CMakeExtension("controller._core")], cmdclass={"build_ext": CMakeBuild})

"""Packaging: the license file pyproject declares, one version source, the type marker, the changelog, extras."""

from __future__ import annotations

import importlib.metadata as md
from pathlib import Path

import pytest

import vkc_gym

tomllib = pytest.importorskip("tomllib", reason="Python 3.11+ reads pyproject.toml with tomllib")

ROOT = Path(__file__).resolve().parents[1]


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_license_file_is_the_declared_bsd_3_clause():
    project = _pyproject()["project"]
    assert project["license"] == "BSD-3-Clause" and project["license-files"] == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("BSD 3-Clause License") and "Neither the name of the copyright holder" in text


def test_version_has_one_source():
    py = _pyproject()
    assert "version" not in py["project"] and "version" in py["project"]["dynamic"]
    assert py["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "vkc_gym.__version__"}
    parts = vkc_gym.__version__.split(".")
    assert len(parts) == 3 and all(p.isdigit() for p in parts)
    try:
        installed = md.version("vkc-gym")
    except md.PackageNotFoundError:  # pragma: no cover - run from a bare checkout
        pytest.skip("vkc-gym is not installed")
    assert installed == vkc_gym.__version__


def test_typed_marker_and_changelog_ship():
    assert (ROOT / "vkc_gym" / "py.typed").is_file()
    assert "py.typed" in _pyproject()["tool"]["setuptools"]["package-data"]["vkc_gym"]
    assert (ROOT / "CHANGELOG.md").read_text().startswith("# Changelog")


def test_extras_torch_range_and_video():
    extras = _pyproject()["project"]["optional-dependencies"]
    (torch,) = [r for r in extras["train"] if r.startswith("torch")]
    assert "==" not in torch and ">=" in torch
    assert any(r.startswith("moviepy") for r in extras["video"])
    assert "video" in (ROOT / "Makefile").read_text().split("install --quiet -e")[1].split("\n")[0]


def test_default_dependencies_bring_what_the_default_paths_import():
    """gymnasium's MuJoCo renderer (vkc_gym.envs.rendering) imports imageio, which only its ``mujoco`` extra brings:
    without it ``make eval`` and a plain ``pip install .`` could not make an env (scripts/check_install.py proves
    it in a venv with exactly ``make eval``'s install)."""
    deps = _pyproject()["project"]["dependencies"]
    assert any(d.startswith("gymnasium[mujoco]") for d in deps)


def test_the_controller_exports_are_the_listed_ones():
    import controller

    assert sorted(controller.__all__) == sorted(controller._EXPORTS)
    for name in controller.__all__:
        assert getattr(controller, name) is not None
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        controller.nope


def test_the_build_folder_is_keyed_on_the_build_environment(tmp_path, monkeypatch):
    """A second ``pip install`` runs in a new isolated environment: its CMake cache must not be the first one's,
    which points into a deleted folder (the compiled core was silently lost that way); stale folders are pruned."""
    import importlib.util
    import json
    import sys

    spec = importlib.util.spec_from_file_location("vkc_setup", ROOT / "setup.py")
    setup_py = importlib.util.module_from_spec(spec)
    monkeypatch.setattr("setuptools.setup", lambda **kw: None)
    spec.loader.exec_module(setup_py)
    key = setup_py.build_key()
    monkeypatch.setattr(sys, "path", [*sys.path, str(tmp_path / "pip-build-env-xyz" / "overlay")])
    assert setup_py.build_key() != key
    gone, alive, legacy = tmp_path / "vkc_core-gone", tmp_path / "vkc_core-alive", tmp_path / "vkc_core"
    for d in (gone, alive, legacy):
        d.mkdir()
    (gone / "vkc_build_key.json").write_text(json.dumps({"paths": [str(tmp_path / "deleted-env")]}))
    (alive / "vkc_build_key.json").write_text(json.dumps({"paths": [str(tmp_path)]}))
    keep = tmp_path / "vkc_core-new"
    setup_py._prune_stale_builds(tmp_path, keep=keep)
    assert alive.is_dir() and not gone.exists() and not legacy.exists()


@pytest.mark.slow
def test_the_sdist_builds_a_wheel_that_holds_the_compiled_core(tmp_path):
    """``python -m build`` as a packager runs it (here without isolation, on this environment's pin and osqp):
    the sdist carries the CMake project and the C++/C sources, and the wheel built from that sdist (not from the
    checkout) contains ``controller/_core*.so`` and a build record that says it was built."""
    import json
    import subprocess
    import sys
    import tarfile
    import zipfile

    pytest.importorskip("build", reason="the test extra's build package")
    dist = tmp_path / "dist"
    subprocess.run(
        [sys.executable, "-m", "build", "--sdist", "--no-isolation", "--outdir", str(dist), str(ROOT)],
        check=True,
        capture_output=True,
    )
    (sdist,) = dist.glob("vkc_gym-*.tar.gz")
    with tarfile.open(sdist) as tar:
        names = {n.split("/", 1)[1] for n in tar.getnames() if "/" in n}
        tar.extractall(tmp_path / "src", filter="data")
    for required in ("CMakeLists.txt", "setup.py", "LICENSE", "CHANGELOG.md", "native/bindings.cpp", "native/core.hpp"):
        assert required in names, f"the sdist lacks {required}"
    assert any(n.startswith("native/osqp_shim/") and n.endswith(".c") for n in names)
    assert not any(n.endswith(".so") or n.endswith("_core_build.json") for n in names)
    (src,) = (tmp_path / "src").iterdir()
    subprocess.run(
        [sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir", str(dist), str(src)],
        check=True,
        capture_output=True,
    )
    (wheel,) = dist.glob("vkc_gym-*.whl")
    with zipfile.ZipFile(wheel) as whl:
        names = whl.namelist()
        assert any(n.startswith("controller/_core") and n.endswith(".so") for n in names), names
        record = json.loads(whl.read("controller/_core_build.json"))
    assert record["built"] is True and record["cause"] == ""
    assert any(n.startswith("training/shipped/table_carry_residual/") for n in names)

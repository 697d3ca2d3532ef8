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

"""scripts/check_install.py: every module of the four packages imports and every env id makes for both robots.

CI runs the script itself in a venv with exactly ``make eval``'s install (``make check-install``), where no test,
dev or video extra can hide a missing dependency; here its import and make parts run in the test environment."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("check_install", ROOT / "scripts" / "check_install.py")
check_install = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(check_install)


def test_every_module_of_the_four_packages_imports():
    names = check_install.module_names()
    for package in check_install.PACKAGES:
        assert package in names
    assert "controller.native" in names and "vkc_gym.envs.table_carry" in names and "training.search" in names
    assert check_install.import_all() == []


def test_every_env_id_makes_resets_and_steps_for_every_robot():
    import vkc_gym

    assert check_install.env_ids() == sorted(vkc_gym.ENV_IDS)
    assert check_install.robots() == ["pr2", "tiago_dual"]
    assert check_install.make_all(steps=2) == []


def test_a_failing_import_is_reported_not_raised(tmp_path, monkeypatch):
    (tmp_path / "broken_pkg").mkdir()
    (tmp_path / "broken_pkg" / "__init__.py").write_text("")
    (tmp_path / "broken_pkg" / "bad.py").write_text("import no_such_module_here\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    (line,) = check_install.import_all(("broken_pkg",))
    assert line.startswith("import broken_pkg.bad: ModuleNotFoundError") and "no_such_module_here" in line

"""controller.native: which backend runs and, when the compiled core is missing, the plain cause and the fix.

(The compiled tick itself against the Python path is tests/test_native.py.)"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from controller import native


def test_python_m_controller_native_prints_the_backend():
    proc = subprocess.run([sys.executable, "-m", "controller.native"], capture_output=True, text=True)
    assert proc.stdout.startswith(f"controller backend: {native.BACKEND}")
    assert proc.returncode == (0 if native.AVAILABLE else 1)
    assert "RuntimeWarning" not in proc.stderr  # the module runs once: controller/__init__ does not import it


def _load_without_the_extension(monkeypatch, tmp_path, record):
    path = tmp_path / "_core_build.json"
    if record is not None:
        path.write_text(json.dumps(record))
    monkeypatch.setattr(native, "BUILD_RECORD", path)
    real = native.importlib.util.find_spec
    monkeypatch.setattr(
        native.importlib.util, "find_spec", lambda name, *a: None if name == "controller._core" else real(name, *a)
    )
    return native._load_core()


def test_a_core_that_was_not_built_is_named_with_the_recorded_cause_and_fix(monkeypatch, tmp_path):
    core, cause, fix = _load_without_the_extension(
        monkeypatch, tmp_path, {"built": False, "cause": "cmake was not found", "fix": "apt-get install cmake"}
    )
    assert core is None
    assert cause == "the compiled core was not built: cmake was not found"
    assert fix == "apt-get install cmake"


def test_without_a_build_record_the_cause_says_it_was_not_built_not_a_circular_import(monkeypatch, tmp_path):
    monkeypatch.setattr(native, "__file__", str(tmp_path / "site-packages" / "controller" / "native.py"))
    core, cause, fix = _load_without_the_extension(monkeypatch, tmp_path, None)
    assert core is None and "partially initialized" not in cause
    assert cause == "the compiled core was not built: controller._core is not in this installation"
    assert "g++" in fix and "cmake" in fix and "reinstall" in fix


def test_a_source_folder_without_the_core_is_named_as_the_cause(monkeypatch, tmp_path):
    """``python -m controller.native`` run from a checkout imports the checkout's controller/, not the installed
    package: the message says so, and how to build in place."""
    core, cause, fix = _load_without_the_extension(monkeypatch, tmp_path, None)  # native.py of this checkout
    root = str(native.Path(native.__file__).resolve().parent.parent)
    assert core is None and cause.startswith(f"the compiled core was not built in the source folder {root}")
    assert "shadows an installed vkc-gym" in cause and "make install" in fix


def test_the_python_backend_line_carries_the_cause_and_the_fix(monkeypatch):
    monkeypatch.setattr(native, "AVAILABLE", False)
    monkeypatch.setattr(native, "UNAVAILABLE_REASON", "the compiled core was not built: x. Fix: y")
    assert native.describe() == "controller backend: python (the compiled core was not built: x. Fix: y)"
    assert native.main() == 1


def test_a_record_of_a_successful_build_without_its_extension_is_not_the_cause(monkeypatch, tmp_path):
    """``make clean`` style: the extension removed, its record ("built") left: the cause is not an empty string."""
    monkeypatch.setattr(native, "__file__", str(tmp_path / "site-packages" / "controller" / "native.py"))
    core, cause, _ = _load_without_the_extension(monkeypatch, tmp_path, {"built": True, "cause": "", "fix": ""})
    assert core is None and cause == "the compiled core was not built: controller._core is not in this installation"


@pytest.mark.skipif(not native.AVAILABLE, reason="no compiled core in this installation")
def test_a_built_core_has_a_record_that_says_so():
    record = native.read_build_record()
    assert record.get("built") is True, record

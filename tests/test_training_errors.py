"""training.errors: a missing optional extra is one line that names the extra and how to install it."""

from __future__ import annotations

import sys

import pytest

from training.errors import EXTRA_MODULES, MissingExtraError, TrainingError, require_extra


def test_an_installed_extra_passes():
    require_extra("train", "vkc-train")


@pytest.mark.parametrize("extra", sorted(EXTRA_MODULES))
def test_a_missing_module_names_the_extra_and_the_pip_command(monkeypatch, extra):
    module = EXTRA_MODULES[extra][-1]
    monkeypatch.setitem(sys.modules, module, None)  # import → ModuleNotFoundError
    with pytest.raises(MissingExtraError) as err:
        require_extra(extra, "this command")
    message = str(err.value)
    assert "\n" not in message and isinstance(err.value, TrainingError)
    assert message.startswith(f"this command needs the {extra!r} extra (module {module!r} is missing)")
    assert f"pip install 'vkc-gym[{extra}]'" in message


@pytest.mark.parametrize(
    ("argv", "extra", "module"),
    [
        (["training.bench", "--steps", "1"], "train", "torch"),
        (["training.search", "tune"], "search", "ray"),
    ],
)
def test_the_training_commands_exit_2_with_that_line(argv, extra, module):
    import subprocess

    code = (
        f"import sys, runpy; sys.modules[{module!r}] = None; sys.argv = {argv!r};"
        f" runpy.run_module({argv[0]!r}, run_name='__main__')"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 2, proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert f"needs the {extra!r} extra (module {module!r} is missing)" in line

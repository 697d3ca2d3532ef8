"""Every python code block of README.md and of the docs pages (docs/*.md) runs as written, each in a fresh
namespace in the repository root, and prints something (a snippet that prints nothing shows a reader nothing)."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```python\n(.*?)^```", flags=re.S | re.M)
BLOCKS = [
    (f"{page.relative_to(ROOT)} python block {i + 1}", code)
    for page in PAGES
    for i, code in enumerate(FENCE.findall(page.read_text()))
]


def test_the_readme_and_the_docs_have_python_snippets():
    pages = {name.split(" python block")[0] for name, _ in BLOCKS}
    assert "README.md" in pages
    assert len([p for p in pages if p.startswith("docs/")]) >= 4, pages


@pytest.mark.parametrize("name,code", BLOCKS, ids=[name for name, _ in BLOCKS])
def test_python_block_runs(name, code, monkeypatch, capsys):
    monkeypatch.chdir(ROOT)
    os.environ.setdefault("MUJOCO_GL", "egl")
    exec(compile(code, name, "exec"), {"__name__": name.replace(" ", "_")})
    assert capsys.readouterr().out.strip(), f"{name} prints nothing"

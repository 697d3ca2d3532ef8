"""Print the requirements of one of pyproject.toml's extras, one a line (``make docs`` installs the ``docs`` extra
with them, without reinstalling the package itself and so without rebuilding its compiled core).

    python scripts/extra_requirements.py docs
"""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

PYPROJECT = Path(__file__).resolve().parent.parent / "pyproject.toml"


def extra(name: str) -> list[str]:
    try:
        import tomllib  # Python ≥ 3.11
    except ImportError:  # 3.10: the extra's one-line list, as this project writes them
        m = re.search(rf"^{re.escape(name)} = (\[.*\])\s*$", PYPROJECT.read_text(), flags=re.M)
        if m is None:
            raise SystemExit(f"extra_requirements: no one-line extra {name!r} in {PYPROJECT}") from None
        return list(ast.literal_eval(m.group(1)))
    extras = tomllib.loads(PYPROJECT.read_text())["project"]["optional-dependencies"]
    if name not in extras:
        raise SystemExit(f"extra_requirements: no extra {name!r}; valid: {', '.join(extras)}")
    return list(extras[name])


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit("usage: python scripts/extra_requirements.py EXTRA")
    print("\n".join(extra(sys.argv[1])))

"""Markdown pieces in the code's docstrings, read for the docs: the env classes' Gymnasium-style ``## Section``
headers and pipe tables (``| name | size | content |``), which are not reStructuredText."""

from __future__ import annotations

import re

SECTION = re.compile(r"^## (.+?)\s*$")
ROW = re.compile(r"^\s*\|(.*)\|\s*$")
RULE = re.compile(r"^\s*\|?\s*:?-{3,}")
RST_RULE = re.compile(r"=+(\s+=+)+")


def sections(doc: str) -> dict[str, list[str]]:
    """``{title: lines}`` of a docstring split at its ``## Title`` lines (text before the first: key ``""``)."""
    out: dict[str, list[str]] = {"": []}
    key = ""
    for line in doc.splitlines():
        m = SECTION.match(line)
        if m:
            key = m.group(1)
            out[key] = []
        else:
            out[key].append(line)
    return out


def split_table(lines: list[str]) -> tuple[list[list[str]], list[str], list[str]]:
    """The first pipe table in ``lines``: ``(rows, lines before, lines after)``. A row whose first cell is empty
    continues the row above (the docstrings wrap long cells that way); the header and rule rows are dropped."""
    rows: list[list[str]] = []
    start = end = None
    for i, line in enumerate(lines):
        m = ROW.match(line)
        if m and start is None:
            start = i
        if start is not None and not m:
            end = i
            break
    if start is None:
        return [], lines, []
    end = len(lines) if end is None else end
    body = [ln for ln in lines[start + 1 : end] if not RULE.match(ln)]
    for line in body:
        cells = [c.strip() for c in ROW.match(line).group(1).split("|")]
        if rows and not cells[0]:
            for k, c in enumerate(cells[1:], start=1):
                if c:
                    rows[-1][k] = f"{rows[-1][k]} {c}".strip()
        else:
            rows.append(cells)
    return rows, lines[:start], lines[end:]


def list_table(
    header: list[str], rows: list[list[str]], widths: list[int] | None = None, indent: str = ""
) -> list[str]:
    """An RST ``list-table`` of ``rows`` under ``header``."""
    out = [f"{indent}.. list-table::", f"{indent}   :header-rows: 1"]
    if widths:
        out.append(f"{indent}   :widths: {' '.join(map(str, widths))}")
    out.append("")
    for row in [header, *rows]:
        for k, cell in enumerate(row):
            out.append(f"{indent}   {'* -' if k == 0 else '  -'} {cell if cell else ' '}")
    out.append("")
    return out


def to_rst(lines: list[str]) -> list[str]:
    """Docstring lines with their pipe tables turned into ``list-table`` and ``## Title`` lines into rubrics."""
    out: list[str] = []
    rest = list(lines)
    while True:
        rows, before, after = split_table(rest)
        for line in before:
            m = SECTION.match(line.strip())
            out.extend([f".. rubric:: {m.group(1)}", ""] if m else [line])
        if not rows:
            break
        header = [c.strip() for c in ROW.match(rest[len(before)]).group(1).split("|")]
        indent = re.match(r"\s*", rest[len(before)]).group(0)
        out.extend(["", *list_table(header, rows, indent=indent)])
        rest = after
    return out


def join_hanging_lines(lines: list[str]) -> list[str]:
    """The house style's hanging indents as reStructuredText reads them: a line followed, with no blank line, by
    deeper-indented lines (``name: text`` then its continuation, as in ``ControllerConfig``'s and the env classes'
    argument lists) is one paragraph line. Literal blocks (after ``::``), directives and simple tables are kept."""
    out: list[str] = []
    literal_indent = None  # inside a literal block or directive: the introducer's indentation
    in_table = False
    for line in lines:
        stripped = line.strip()
        indent = len(line) - len(line.lstrip())
        if literal_indent is not None:
            if stripped and indent <= literal_indent:
                literal_indent = None
            else:
                out.append(line)
                continue
        if RST_RULE.fullmatch(stripped):  # a simple table runs from a rule to the blank line after a rule
            in_table = True
            out.append(line)
            continue
        if in_table and not stripped and out and RST_RULE.fullmatch(out[-1].strip()):
            in_table = False
        prev = out[-1] if out else ""
        prev_indent = len(prev) - len(prev.lstrip())
        if (
            stripped
            and prev.strip()
            and indent > prev_indent
            and not in_table
            and not prev.rstrip().endswith("::")
            and not prev.lstrip().startswith((".. ", "- ", "* ", ":"))
            and not re.match(r"\s*(\d+\.|#\.) ", prev)
        ):
            out[-1] = f"{prev.rstrip()} {stripped}"
        else:
            out.append(line)
        if stripped.endswith("::") or stripped.startswith(".. "):
            literal_indent = indent
    return out

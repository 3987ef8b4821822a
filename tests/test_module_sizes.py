"""No module of the package is over 450 lines unless it says why at its top."""

from __future__ import annotations

import ast
from pathlib import Path

LIMIT = 450
PACKAGE = Path(__file__).resolve().parents[1] / "t4t_ar"


def test_a_long_module_says_why_at_its_top() -> None:
    unexplained = []
    for path in sorted(PACKAGE.rglob("*.py")):
        text = path.read_text()
        if text.count("\n") > LIMIT and f"Longer than {LIMIT} lines on purpose" not in (ast.get_docstring(
                ast.parse(text)) or ""):
            unexplained.append(str(path.relative_to(PACKAGE.parent)))
    assert unexplained == []

"""Imports point one way: the core never imports the CLI, click or rich; only cli.py imports click and rich."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "mocapshape"
TERMINAL = {"click", "rich"}
FRONT_ENDS = {"cli", "__main__"}


def imported_modules(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            prefix = "mocapshape." if node.level else ""
            names.add(prefix + (node.module or ""))
    return names


def test_only_the_cli_imports_click_or_rich_and_nothing_imports_the_cli():
    for path in PACKAGE.glob("*.py"):
        if path.stem in FRONT_ENDS:
            continue
        modules = imported_modules(path)
        assert not {m.split(".")[0] for m in modules} & TERMINAL, f"{path.name} imports a terminal library"
        assert "mocapshape.cli" not in modules, f"{path.name} imports the CLI"


def test_maths_modules_know_nothing_of_files_or_motions():
    for stem in ("so3", "groupcurve", "srv", "elastic"):
        path = PACKAGE / f"{stem}.py"
        if path.exists():
            modules = imported_modules(path)
            assert not modules & {"mocapshape.bvh", "mocapshape.motion", "mocapshape.output"}, stem

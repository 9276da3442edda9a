"""Imports point one way, by an explicit table of layers: base < maths < model < operations < pictures < cli.

A module may import modules of its own layer and of the layers below it, never above. Terminal libraries (click,
rich) are imported only by the CLI, picture libraries (matplotlib, Pillow) only by the picture modules. Every
module of the package must be in the table, so a new module has to be placed.
"""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "mocapshape"

LAYERS = [
    ("base", {"errors", "version", "limits"}),
    ("maths", {"so3", "manifold", "srv", "elastic", "smoothing", "heading", "jit"}),
    (
        "model",
        {
            "skeleton",
            "motion",
            "bvh",
            "output",
            "metric",
            "configuration",
            "joint_rotations",
            "bone_directions",
            "correspondence",
            "joint_maps",
            "tables",
        },
    ),
    (
        "operations",
        {
            "prepared",
            "comparison",
            "alignment",
            "blending",
            "closing",
            "contacts",
            "footskate",
            "landmarks",
            "footplant",
            "editing",
            "batch",
            "batch.inputs",
            "batch.cache",
            "batch.backends",
            "batch.pairlog",
            "batch.classification",
            "batch.matrix",
        },
    ),
    ("pictures", {"export", "plots", "render"}),
    ("cli", {"cli", "__main__"}),
    ("facade", {"__init__"}),
]
RANK = {module: rank for rank, (_, modules) in enumerate(LAYERS) for module in modules}
TERMINAL = {"click", "rich"}
PICTURES = {"matplotlib", "PIL"}


def module_name(path: Path) -> str:
    relative = path.relative_to(PACKAGE).with_suffix("")
    parts = list(relative.parts)
    if parts[-1] == "__init__" and len(parts) > 1:
        parts = parts[:-1]
    return ".".join(parts)


def imports(path: Path) -> tuple[set[str], set[str]]:
    """(package modules, external top-level packages) imported by a file; relative imports resolved."""
    package_parts = module_name(path).split(".")[:-1] if path.name != "__init__.py" else module_name(path).split(".")
    if module_name(path) == "__init__":
        package_parts = []
    internal, external = set(), set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("mocapshape"):
                    internal.add(alias.name.removeprefix("mocapshape").lstrip(".") or "__init__")
                else:
                    external.add(alias.name.split(".")[0])
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package_parts[: len(package_parts) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
                names = [target] if node.module else [".".join(base + [a.name]) for a in node.names]
                internal.update(name or "__init__" for name in names)
            elif (node.module or "").startswith("mocapshape"):
                internal.add(node.module.removeprefix("mocapshape").lstrip(".") or "__init__")
            else:
                external.add((node.module or "").split(".")[0])
    return internal, external


MODULES = sorted(PACKAGE.rglob("*.py"))


def test_every_module_has_a_layer():
    missing = [module_name(p) for p in MODULES if module_name(p) not in RANK]
    assert not missing, f"place these modules in LAYERS: {missing}"


def test_imports_only_point_down_or_sideways():
    upward = []
    for path in MODULES:
        name = module_name(path)
        for target in imports(path)[0]:
            if target in RANK and RANK[target] > RANK[name]:
                upward.append(f"{name} ({LAYERS[RANK[name]][0]}) imports {target} ({LAYERS[RANK[target]][0]})")
    assert not upward, upward


def test_terminal_libraries_only_in_the_cli_and_picture_libraries_only_in_pictures():
    for path in MODULES:
        name, external = module_name(path), imports(path)[1]
        if LAYERS[RANK[name]][0] != "cli":
            assert not external & TERMINAL, f"{name} imports {external & TERMINAL}"
        if LAYERS[RANK[name]][0] != "pictures":
            assert not external & PICTURES, f"{name} imports {external & PICTURES}"


def test_the_table_sees_relative_imports():
    """A check that cannot fail is no check: the resolver must find what closing.py imports."""
    internal, external = imports(PACKAGE / "closing.py")
    assert {"configuration", "manifold", "srv"} <= internal and "numpy" in external
    assert "comparison" in imports(PACKAGE / "batch" / "backends.py")[0]

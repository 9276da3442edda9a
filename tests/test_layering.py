"""Imports point one way, by an explicit table of packages: base < elastic < geometry < model < io < feet <
operations < batch < statistics < takes < pictures < cli.

A module may import modules of its own package and of the packages below it, never above. Terminal libraries
(click, rich) are imported only by the CLI, picture libraries (matplotlib, Pillow) only by the picture package.
Every module belongs to a package of the table (the top-level modules to ``base``), so a new package has to be
placed.
"""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "mocapshape"

LAYERS = [
    (
        "base",
        {"errors", "version", "limits", "memory", "jit", "easing"},
    ),  # top-level modules that import only each other
    ("elastic", {"elastic"}),  # the DP over warps: arrays only
    ("geometry", {"geometry"}),  # SO(3), the product manifolds, SRVs, smoothing, heading: arrays only
    ("model", {"model"}),  # skeleton, motion, correspondence, metric and the configurations of a motion
    ("io", {"io"}),  # BVH, tables, atomic output, exports
    ("feet", {"feet"}),  # contacts, foot quality, footplants, landmarks
    ("operations", {"operations"}),  # prepare, compare, align, blend, close, concat
    ("batch", {"batch"}),
    ("statistics", {"statistics"}),  # means, modes and gait bands of motion sets (registrations on batch backends)
    ("takes", {"takes"}),  # long takes: cycles, and elastic search of a clip in them (uses the batch's workers)
    ("pictures", {"pictures"}),
    ("cli", {"cli", "__main__"}),
    ("facade", {"__init__"}),
]
RANK_OF_PACKAGE = {package: rank for rank, (_, packages) in enumerate(LAYERS) for package in packages}


def rank(module: str) -> int | None:
    """The layer of a dotted module name (relative to mocapshape): that of its top-level package or module."""
    return RANK_OF_PACKAGE.get(module.split(".")[0])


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
    missing = [module_name(p) for p in MODULES if rank(module_name(p)) is None]
    assert not missing, f"place these modules in LAYERS: {missing}"


def test_imports_only_point_down_or_sideways():
    upward = []
    for path in MODULES:
        name = module_name(path)
        for target in imports(path)[0]:
            here, there = rank(name), rank(target)
            assert here is not None and there is not None, (name, target)
            if there > here:
                upward.append(f"{name} ({LAYERS[here][0]}) imports {target} ({LAYERS[there][0]})")
    assert not upward, upward


def test_terminal_libraries_only_in_the_cli_and_picture_libraries_only_in_pictures():
    for path in MODULES:
        name, external = module_name(path), imports(path)[1]
        layer = LAYERS[rank(name) or 0][0]
        if layer != "cli":
            assert not external & TERMINAL, f"{name} imports {external & TERMINAL}"
        if layer != "pictures":
            assert not external & PICTURES, f"{name} imports {external & PICTURES}"


def test_the_table_sees_relative_imports():
    """A check that cannot fail is no check: the resolver must find what closing.py imports."""
    internal, external = imports(PACKAGE / "operations" / "closing.py")
    assert {"model.configuration", "geometry.manifold", "geometry.srv", "operations.prepared"} <= internal
    assert "numpy" in external
    assert "operations.windows" in imports(PACKAGE / "batch" / "backends.py")[0]


def test_an_upward_import_is_found():
    """The rule itself: a model module importing an operation would rank above its own layer."""
    assert rank("operations.blending") > rank("model.editing") > rank("geometry.so3") > rank("elastic")


def test_the_group_help_loads_no_numerical_library():
    """``mocapshape --help`` imports the command modules only: library modules are imported inside the commands,
    choices that are library constants are read when first needed, and rich's consoles are made on first use."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from click.testing import CliRunner\n"
        "from mocapshape.cli import cli\n"
        "result = CliRunner().invoke(cli, ['--help'])\n"
        "assert result.exit_code == 0 and 'blend' in result.output, result.output\n"
        "print(' '.join(sorted(m for m in ('numba', 'scipy', 'matplotlib', 'numpy', 'rich') if m in sys.modules)))\n"
    )
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert loaded == []


def test_library_choices_are_the_library_constants():
    from mocapshape.cli.types import LibraryChoice
    from mocapshape.model.metric import GEOMETRIES

    choice = LibraryChoice("..model.metric", "GEOMETRIES")
    assert choice.choices == tuple(GEOMETRIES)
    assert choice.convert("rotations", None, None) == "rotations"

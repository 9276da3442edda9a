"""Mutation testing of the core modules with mutmut (``make mutate``; not part of ``make test`` or CI: it is slow).

Each module is mutated on its own, in ``build/mutate/<module>/`` (a generated ``pyproject.toml`` whose
``[tool.mutmut]`` section names the module and its fast tests; the sources, tests and fixtures are linked in), so
every mutant runs only the module's own tests (and of those, only the ones that call the mutated function). Then
this prints the mutation score per module and every surviving mutant with file:line and its change.

Known equivalent mutants (no test can tell them from the original) are listed with a one-line reason each in
``bench/mutants_equivalent.txt`` and left out of the score.

    python bench/mutate.py                    # every module (an hour or more on 2 cores)
    python bench/mutate.py srv heading        # some of them
    python bench/mutate.py --report           # only print the scores of what was run before
    python bench/mutate.py srv --fresh        # forget earlier results of these modules first

Needs the ``dev`` extra (``pip install -e '.[test,dev]'``).
"""

import argparse
import ast
import difflib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
WORK = ROOT / "build" / "mutate"
EQUIVALENT = ROOT / "bench" / "mutants_equivalent.txt"

# module name -> (source file, its fast tests: pytest arguments)
MODULES = {
    "so3": ("mocapshape/geometry/so3.py", ["tests/geometry/test_so3.py", "tests/geometry/test_known_answers.py"]),
    "srv": ("mocapshape/geometry/srv.py", ["tests/geometry/test_srv.py", "tests/geometry/test_known_answers.py"]),
    "manifold": (
        "mocapshape/geometry/manifold.py",
        ["tests/geometry/test_manifold.py", "tests/geometry/test_srv.py", "tests/geometry/test_known_answers.py"],
    ),
    "heading": (
        "mocapshape/geometry/heading.py",
        ["tests/geometry/test_known_answers.py", "tests/geometry/test_heading.py", "-k", "not on_the_fixtures"],
    ),
    "warp": (
        "mocapshape/elastic/warp.py",
        ["tests/elastic/test_known_costs.py", "tests/elastic/test_elastic.py", "tests/elastic/test_elastic_ends.py"],
    ),
    "driver": (
        "mocapshape/elastic/driver.py",
        ["tests/elastic/test_known_costs.py", "tests/elastic/test_elastic.py", "tests/elastic/test_elastic_ends.py"],
    ),
    "bvh_parse": (
        "mocapshape/io/bvh_parse.py",
        ["tests/io/test_bvh.py", "tests/io/test_bvh_parse_known.py", "tests/cli/test_hostile.py"]
        + ["-k", "not (row01 or row05 or row11 or row12 or row17)"],
    ),
    "contacts": (
        "mocapshape/feet/contacts.py",
        ["tests/feet/test_contacts_synthetic.py", "tests/feet/test_contacts.py", "tests/test_readme_claims.py"]
        + ["-k", "not readme_claims or footstrikes"],
    ),
    "ik": ("mocapshape/feet/ik.py", ["tests/feet/test_footplant.py"]),
    "closing": (
        "mocapshape/operations/closing.py",
        ["tests/operations/test_closing_known.py", "tests/operations/test_closing_flow.py"],
    ),
}

PYTEST_ARGS = ["-p", "no:cacheprovider", "-x", "-q", "-m", "not slow and not blender", "--hypothesis-seed=0"]
LINKS = ("mocapshape", "tests", "data", "conftest.py", "Makefile", "README.md")  # some tests read the last two


def configure(name: str) -> Path:
    """The module's work folder: links to the sources, tests and fixtures, and a pyproject.toml for mutmut."""
    source, tests = MODULES[name]
    folder = WORK / name
    folder.mkdir(parents=True, exist_ok=True)
    for link in LINKS:
        target = folder / link
        if not target.exists():
            target.symlink_to(ROOT / link)
    settings = {
        "source_paths": ["mocapshape"],
        "only_mutate": [source],
        "also_copy": ["data", "conftest.py", "Makefile", "README.md"],
        "pytest_add_cli_args": PYTEST_ARGS,
        "pytest_add_cli_args_test_selection": tests,
        "use_git_change_detection": False,
    }
    lines = [f"{key} = {json.dumps(value)}" for key, value in settings.items()]
    text = (ROOT / "pyproject.toml").read_text() + "\n[tool.mutmut]\n" + "\n".join(lines) + "\n"
    (folder / "pyproject.toml").write_text(text)
    return folder


def mutmut() -> str:
    found = Path(sys.executable).parent / "mutmut"
    return str(found) if found.exists() else shutil.which("mutmut") or "mutmut"


def run(name: str, fresh: bool, children: int) -> None:
    folder = configure(name)
    if fresh:
        shutil.rmtree(folder / "mutants", ignore_errors=True)
    print(f"== {name}: mutmut run in {folder.relative_to(ROOT)}", flush=True)
    environment = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    subprocess.run([mutmut(), "run", "--max-children", str(children)], cwd=folder, env=environment, check=False)


def equivalents() -> dict[str, str]:
    """Mutant name -> reason, from bench/mutants_equivalent.txt (``name  reason``; # comments)."""
    listed = {}
    for line in EQUIVALENT.read_text().splitlines() if EQUIVALENT.exists() else []:
        line = line.split("#", 1)[0].strip() if line.lstrip().startswith("#") else line.strip()
        if line:
            key, _, reason = line.partition(" ")
            listed[key] = reason.strip()
    return listed


KILLED = {1, 3, 36, 37, -24, 24, 152, 255, -11, -9}  # failed, errored, timed out, crashed
STATUS = {0: "survived", 5: "no tests", 33: "no tests", 34: "skipped", None: "not checked"}


def functions(path: Path) -> dict[str, str]:
    """Source of every function in a mutmut-generated file, by name (originals end in ``__mutmut_orig``)."""
    text = path.read_text()
    lines = text.splitlines()
    return {
        node.name: "\n".join(lines[node.lineno - 1 : node.end_lineno])
        for node in ast.walk(ast.parse(text))
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
    }


def changed_line(sources: dict[str, str], key: str) -> str:
    """The mutant's change: the original's lines it removes and the lines it has instead (``- old | + new``)."""
    name = key.rsplit(".", 1)[1]
    original = sources.get(name.rsplit("__mutmut_", 1)[0] + "__mutmut_orig", "").splitlines()
    mutant = sources.get(name, "").splitlines()[1:]  # without the def line, whose name differs
    lines = [line for line in difflib.ndiff(original[1:], mutant) if line[:2] in ("- ", "+ ")]
    return " | ".join(line[0] + " " + line[2:].strip() for line in lines)[:240]


def report(names: list[str], show: bool = True) -> dict[str, float]:
    listed = equivalents()
    scores = {}
    print(
        f"\n{'module':<12} {'mutants':>7} {'killed':>6} {'survived':>8} {'no tests':>8} {'equivalent':>10} {'score':>7}"
    )
    survivors: list[str] = []
    seen: set[str] = set()
    for name in names:
        source = MODULES[name][0]
        folder = WORK / name
        meta = folder / "mutants" / (source + ".meta")
        if not meta.exists():
            print(f"{name:<12} (not run)")
            continue
        data = json.loads(meta.read_text())
        codes, spans = data["exit_code_by_key"], data.get("source_span_by_key", {})
        seen |= set(codes)
        equivalent = [k for k in codes if k in listed and codes[k] not in KILLED]
        killed = [k for k in codes if codes[k] in KILLED]
        alive = [k for k in codes if codes[k] not in KILLED and k not in listed]
        untested = [k for k in alive if codes[k] in (5, 33)]
        unchecked = [k for k in alive if codes[k] is None]  # the run stopped (or failed) before them
        counted = len(codes) - len(equivalent) - len(unchecked)
        score = len(killed) / counted if counted else float("nan")  # nan: nothing checked yet
        scores[name] = score
        print(
            f"{name:<12} {len(codes):>7} {len(killed):>6} {len(alive) - len(untested) - len(unchecked):>8} "
            f"{len(untested):>8} {len(equivalent):>10} {100 * score:>6.1f}%"
            + (f"  ({len(unchecked)} not checked: the run did not reach them)" if unchecked else "")
        )
        alive = [k for k in alive if k not in unchecked]
        sources = functions(folder / "mutants" / source) if show else {}
        for key in sorted(alive, key=lambda k: (spans.get(k, [0])[0], k)):
            line = spans.get(key, [0])[0]
            status = STATUS.get(codes[key], str(codes[key]))
            change = changed_line(sources, key) if show else ""
            survivors.append(f"  {source}:{line}  {key}  [{status}]  {change}")
    if survivors:
        print("\nsurviving mutants (file:line, mutmut name, status, change):")
        print("\n".join(survivors))
    stale = [k for k in listed if k not in seen]
    if stale and len(names) == len(MODULES):
        print(f"\nentries of {EQUIVALENT.name} that name no mutant (the code moved: renumber them): {stale}")
    return scores


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("modules", nargs="*", help=f"some of {', '.join(MODULES)} (default: all)")
    parser.add_argument("--report", action="store_true", help="only print the scores of earlier runs")
    parser.add_argument("--fresh", action="store_true", help="forget earlier results of these modules first")
    parser.add_argument("--children", type=int, default=os.cpu_count() or 2, help="mutants run in parallel")
    parser.add_argument("--no-diff", action="store_true", help="list survivors without their change")
    arguments = parser.parse_args()
    names = arguments.modules or list(MODULES)
    unknown = [name for name in names if name not in MODULES]
    if unknown:
        parser.error(f"unknown modules {unknown}; choose from {', '.join(MODULES)}")
    if not arguments.report:
        for name in names:
            run(name, arguments.fresh, arguments.children)
    report(names, show=not arguments.no_diff)


if __name__ == "__main__":
    main()

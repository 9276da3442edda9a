"""Benchmark the command line's start-up: ``mocapshape --help`` and ``mocapshape info`` on a fixture, beside
``python -c "import click"`` (the floor: the interpreter and click alone).

Each command runs in a fresh process, as a user runs it: with bytecode caching on (the environment's
``PYTHONDONTWRITEBYTECODE`` removed; the caches go to a temporary ``PYTHONPYCACHEPREFIX``, so nothing is written in
the repository), one warm-up run, then the best of ``--repeats`` wall times. Targets (issue 24): ``--help`` at most
0.3 s and ``info`` at most 0.6 s; the machine's load shows in the click figure, so the margin over click is printed
too. Also lists the heavy libraries each command imported (``-X importtime``): ``--help`` should load neither numpy
nor rich, ``info`` neither numba, scipy nor matplotlib.

Run from the repo root:  .venv/bin/python bench/bench_startup.py [--repeats 7]
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIXTURE = ROOT / "data" / "fixtures" / "cmu_131_01_walk.bvh"
HEAVY = ("numba", "scipy", "matplotlib", "numpy", "rich")
TARGETS = {"mocapshape --help": 0.3, "mocapshape info fixture": 0.6}


def commands() -> dict[str, list[str]]:
    return {
        'python -c "import click"': [sys.executable, "-c", "import click"],
        "mocapshape --help": [sys.executable, "-m", "mocapshape", "--help"],
        "mocapshape info fixture": [sys.executable, "-m", "mocapshape", "info", str(FIXTURE)],
    }


def run(command: list[str], environment: dict[str, str]) -> float:
    started = time.perf_counter()
    subprocess.run(command, env=environment, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    return time.perf_counter() - started


def heavy_imports(command: list[str], environment: dict[str, str]) -> list[str]:
    """The heavy top-level packages ``command`` imported, from ``-X importtime``."""
    traced = [command[0], "-X", "importtime", *command[1:]]
    lines = subprocess.run(traced, env=environment, cwd=ROOT, capture_output=True, text=True).stderr.splitlines()
    names = {line.rsplit("|", 1)[-1].strip().split(".")[0] for line in lines if line.startswith("import time:")}
    return [name for name in HEAVY if name in names]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=7)
    repeats = parser.parse_args().repeats
    with tempfile.TemporaryDirectory(prefix="mocapshape-pycache-") as cache:
        environment = {key: value for key, value in os.environ.items() if key != "PYTHONDONTWRITEBYTECODE"}
        environment["PYTHONPYCACHEPREFIX"] = cache
        results = {}
        for name, command in commands().items():
            run(command, environment)  # warm-up: bytecode caches, the disk cache
            results[name] = min(run(command, environment) for _ in range(repeats))
        floor = results['python -c "import click"']
        print(f"{'command':28} {'best s':>7} {'over click':>10} {'target':>7}  heavy imports")
        failed = False
        for name, seconds in results.items():
            target = TARGETS.get(name)
            verdict = "" if target is None else f"{target:.1f}" + (" ok" if seconds <= target else " MISSED")
            failed |= target is not None and seconds > target
            imported = "" if name.startswith("python") else " ".join(heavy_imports(commands()[name], environment))
            print(f"{name:28} {seconds:7.3f} {seconds - floor:10.3f} {verdict:>7}  {imported or '-'}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

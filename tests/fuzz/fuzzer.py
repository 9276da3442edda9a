"""A seeded mutation fuzzer of the command line over real BVH files: byte, line and number mutations.

Each case cuts a base file (the shared corpus ../shared/bvh/, or data/fixtures/ where it is absent) to a few dozen
frames, applies one to three mutations (lines deleted, duplicated, swapped, split or joined; numbers made NaN, inf,
huge, tiny, negative or malformed; channel counts, braces, keywords, Frames and Frame Time changed; truncation; NUL,
Latin-1, UTF-8, UTF-16 and control bytes; CR-only, CRLF and mixed line endings) and runs one command on it in-process
(click's CliRunner), under a per-case alarm that turns a hang into a failure.

Every command of the command line is fuzzed: info, convert, contacts, distance (a pair; ``batch``: three files with
labels), align, blend, close, concat, render, cycles, search (the mutated file as the query or as the take), mean and
modes (of three motions), index (of three) and query (the mutated clip against an index of two others, or a mutated
index).

The claim checked: no traceback (the result's exception is None or SystemExit), no hang, exit codes only in
{0, 2, 65, 66, 73} (and 1 for ``close``, ``mean`` and ``modes`` when they stop short of the tolerance: close writes
its best loop, mean and modes their last iterate with ``--keep-last``); and where
a command succeeds, what it wrote is sound: strict JSON (no NaN or Infinity), CSV without non-finite numbers, BVH
that mocapshape reads back (``convert``: to the same values), every BVH in a folder written (``--write``, ``modes``)
likewise, and an index that ``query`` loads.

Public names: COMMANDS, ALLOWED, base_files, make_case, run_cases, Summary.
"""

import json
import random
import re
import shutil
import signal
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from click.testing import CliRunner

from mocapshape.batch.index import build_index, load_index
from mocapshape.cli import cli
from mocapshape.io.bvh import read_bvh

ROOT = Path(__file__).resolve().parents[2]
SHARED_BVH = ROOT.parent / "shared" / "bvh"
FIXTURES = ROOT / "data" / "fixtures"
COMMANDS = (
    "info",
    "convert",
    "contacts",
    "distance",
    "batch",
    "align",
    "close",
    "blend",
    "concat",
    "render",
    "cycles",
    "search",
    "mean",
    "modes",
    "index",
    "query",
)
SETS = ("batch", "mean", "modes", "index", "query")  # commands given three motions
ALLOWED = {0, 2, 65, 66, 73}
# the documented exit 1 of an iteration that stopped short of its tolerance: close writes its best loop; mean and
# modes write nothing, or the last iterate with --keep-last
WROTE_ANYWAY = {"close": 1, "mean": 1, "modes": 1}
CASE_SECONDS = 30  # a case running longer is a hang


def base_files() -> list[Path]:
    """The files mutated: the real-file corpus where present, else the bundled fixtures."""
    shared = sorted(SHARED_BVH.glob("*/*.bvh")) if SHARED_BVH.is_dir() else []
    return shared or sorted(FIXTURES.glob("*.bvh"))


@dataclass
class _Base:
    """A base file split into its hierarchy, its Frame Time line and its frame rows (bytes, line endings kept)."""

    name: str
    head: bytes
    frame_time: bytes
    rows: list[bytes]

    def cut(self, start: int, count: int) -> bytes:
        rows = self.rows[start : start + count] or self.rows[:count]
        return self.head + b"Frames: %d\n" % len(rows) + self.frame_time + b"".join(rows)


def _split(path: Path) -> _Base:
    data = path.read_bytes()
    match = re.search(rb"^[ \t]*MOTION[ \t]*\r?\n", data, re.IGNORECASE | re.MULTILINE)
    if match is None:
        raise ValueError(f"{path}: no MOTION line")
    lines = data[match.end() :].splitlines(keepends=True)
    lines = [line if line.endswith(b"\n") else line + b"\n" for line in lines]
    return _Base(path.name, data[: match.end()], lines[1], [line for line in lines[2:] if line.strip()])


NASTY_NUMBERS = [
    b"nan", b"NaN", b"inf", b"-inf", b"1e308", b"-1e308", b"1e309", b"1e-320", b"0", b"-0.0", b"-1", b"-7.5",
    b"99999999999999999999", b"1e9", b"1e10", b"1e300", b"0x10", b"1_000", b"", b"--1", b".", b"1e", b"+", b"1.2.3",
]  # fmt: skip
NASTY_BYTES = [b"\x00", b"\xff\xfe", b"\xe9", "é".encode(), "\u2028".encode(), b"\r", b"\x0b", b"\x1b[31m", b"\x7f"]
KEYWORDS = [b"ROOT", b"JOINT", b"End Site", b"OFFSET", b"CHANNELS", b"MOTION", b"HIERARCHY", b"Frames:", b"Frame Time:"]
_NUMBER = re.compile(rb"-?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def _lines(data: bytes) -> list[bytes]:
    return data.splitlines(keepends=True) or [b""]


def _mutate(data: bytes, rng: random.Random) -> tuple[bytes, str]:
    """One random mutation of ``data``: the new bytes and a short description."""
    kind = rng.choice(
        ["delete line", "duplicate line", "swap lines", "number", "number", "number", "channel count", "brace",
         "truncate", "insert bytes", "line endings", "encoding", "frames line", "frame time", "keyword",
         "channel name", "joint name", "split row", "join rows", "whitespace", "empty", "deep nesting"]
    )  # fmt: skip
    lines = _lines(data)
    k = rng.randrange(len(lines))
    if kind == "delete line":
        return b"".join(lines[:k] + lines[k + 1 :]), f"{kind} {k + 1}"
    if kind == "duplicate line":
        return b"".join(lines[: k + 1] + lines[k:]), f"{kind} {k + 1}"
    if kind == "swap lines":
        j = rng.randrange(len(lines))
        lines[k], lines[j] = lines[j], lines[k]
        return b"".join(lines), f"{kind} {k + 1} {j + 1}"
    if kind == "number":
        spans = [m.span() for m in _NUMBER.finditer(data)]
        if not spans:
            return data, "no number"
        a, b = rng.choice(spans)
        value = rng.choice(NASTY_NUMBERS)
        return data[:a] + value + data[b:], f"number at byte {a} -> {value!r}"
    if kind == "channel count":
        match = rng.choice(list(re.finditer(rb"CHANNELS\s+(\d+)", data)) or [None])
        if match is None:
            return data, "no CHANNELS"
        value = rng.choice([b"0", b"1", b"2", b"4", b"5", b"7", b"99", b"-1", b"3.0", b"x"])
        return data[: match.start(1)] + value + data[match.end(1) :], f"{kind} -> {value!r}"
    if kind == "brace":
        positions = [m.start() for m in re.finditer(rb"[{}]", data)]
        if not positions or rng.random() < 0.3:
            position = rng.randrange(len(data) + 1)
            brace = rng.choice([b"{", b"}"])
            return data[:position] + brace + data[position:], f"insert {brace!r}"
        position = rng.choice(positions)
        return data[:position] + data[position + 1 :], f"delete brace at byte {position}"
    if kind == "truncate":
        position = rng.randrange(len(data) + 1)
        return data[:position], f"truncate at byte {position}"
    if kind == "insert bytes":
        position = rng.randrange(len(data) + 1)
        chunk = rng.choice(NASTY_BYTES)
        return data[:position] + chunk + data[position:], f"insert {chunk!r} at byte {position}"
    if kind == "line endings":
        style = rng.choice(["CR", "CRLF", "mixed"])
        plain = data.replace(b"\r\n", b"\n")
        if style == "CR":
            return plain.replace(b"\n", b"\r"), "CR line endings"
        if style == "CRLF":
            return plain.replace(b"\n", b"\r\n"), "CRLF line endings"
        parts = _lines(plain)
        return b"".join(p.replace(b"\n", rng.choice([b"\n", b"\r", b"\r\n"])) for p in parts), "mixed endings"
    if kind == "encoding":
        text = data.decode("latin-1")
        style = rng.choice(["utf-16", "utf-8 BOM", "latin-1 name", "utf-8 name"])
        if style == "utf-16":
            return text.encode("utf-16"), "UTF-16"
        if style == "utf-8 BOM":
            return b"\xef\xbb\xbf" + data, "UTF-8 BOM"
        name = "Jöint" if style == "utf-8 name" else "Jo\xefnt"
        encoded = name.encode("utf-8" if style == "utf-8 name" else "latin-1")
        return re.sub(rb"(JOINT\s+)\S+", lambda m: m.group(1) + encoded, data, count=1), style
    if kind == "frames line":
        value = rng.choice([b"0", b"-1", b"1", b"2", b"999999999", b"1e3", b"nan", b"", b"3.5", b"100000000000"])
        return re.sub(rb"Frames:[^\r\n]*", b"Frames: " + value, data, count=1), f"Frames: {value!r}"
    if kind == "frame time":
        value = rng.choice([b"0", b"-1", b"1e-320", b"1e308", b"nan", b"inf", b"abc", b"", b"1e-7", b"11", b"10"])
        return re.sub(rb"Frame Time:[^\r\n]*", b"Frame Time: " + value, data, count=1), f"Frame Time: {value!r}"
    if kind == "keyword":
        keyword = rng.choice(KEYWORDS)
        positions = [m.start() for m in re.finditer(re.escape(keyword), data)]
        if not positions:
            return data, "no keyword"
        position = rng.choice(positions)
        replacement = rng.choice([keyword.lower(), keyword[:-1], keyword + keyword[-1:], b"", b"JOINT", b"ROOT"])
        return data[:position] + replacement + data[position + len(keyword) :], f"{keyword!r} -> {replacement!r}"
    if kind == "channel name":
        names = list(re.finditer(rb"[XYZ](?:rotation|position)", data))
        if not names:
            return data, "no channel name"
        match = rng.choice(names)
        value = rng.choice([b"Wrotation", b"Xposition", b"Xrotation", b"rotation", b"Xrot"])
        return data[: match.start()] + value + data[match.end() :], f"channel name -> {value!r}"
    if kind == "joint name":
        names = re.findall(rb"JOINT\s+(\S+)", data)
        if len(names) < 2:
            return data, "no joints"
        source, target = rng.sample(names, 2)
        return data.replace(b"JOINT " + target, b"JOINT " + source, 1), "duplicate joint name"
    if kind == "split row":
        rows = [i for i, line in enumerate(lines) if _NUMBER.match(line.strip()) and len(line.split()) > 3]
        if not rows:
            return data, "no row"
        i = rng.choice(rows)
        tokens = lines[i].split()
        cut = rng.randrange(1, len(tokens))
        lines[i] = b" ".join(tokens[:cut]) + b"\n" + b" ".join(tokens[cut:]) + b"\n"
        return b"".join(lines), f"split line {i + 1}"
    if kind == "join rows":
        if k + 1 >= len(lines):
            return data, "no rows to join"
        lines[k] = lines[k].rstrip(b"\r\n") + b" " + lines[k + 1]
        del lines[k + 1]
        return b"".join(lines), f"join lines {k + 1}, {k + 2}"
    if kind == "whitespace":
        return data.replace(b" ", b"\t") if rng.random() < 0.5 else data.replace(b"\t", b"   "), "whitespace"
    if kind == "empty":
        return rng.choice([b"", b"\n", b"   \r\n", b"HIERARCHY\n", b"MOTION\n"]), "empty file"
    # deep nesting: a chain of joints inserted after the first OFFSET of the root
    match = re.search(rb"OFFSET[^\r\n]*\r?\n", data)
    if match is None:
        return data, "no OFFSET"
    depth = rng.choice([50, 500, 3000])
    chain = b"".join(b"JOINT deep%d\n{\nOFFSET 0 1 0\n" % d for d in range(depth))
    chain += b"End Site\n{\nOFFSET 0 1 0\n}\n" + b"}\n" * depth
    return data[: match.end()] + chain + data[match.end() :], f"deep chain of {depth}"


_NASTY_OPTIONS = ["nan", "inf", "-1", "1e309", "0", "x", "1e7"]  # all out of range (a valid but huge --fps only costs)


def _arguments(command: str, files: list[Path], folder: Path, rng: random.Random) -> list[str]:
    """The command line of one case; sometimes with a hostile option value."""
    a, b = map(str, files[:2])
    out = str(folder / "out")
    if command == "info":
        args = ["info", a] + (["--json"] if rng.random() < 0.7 else [])
    elif command == "convert":
        suffix = rng.choice([".bvh", ".bvh", ".csv", ".json", ".npz"])
        args = ["convert", a, "-o", out + suffix] + (["--frames", "2:"] if rng.random() < 0.2 else [])
    elif command == "contacts":
        args = ["contacts", a] + rng.choice([[], ["--json"], ["--csv"], ["-o", out + ".json"], ["-o", out + ".csv"]])
    elif command == "distance":
        args = ["distance", a, b, "-j", "1", "-q"] + (["--json"] if rng.random() < 0.7 else [])
        args += rng.choice([[], [], ["--geometry", "rotations"], ["--no-align"], ["--heading", "fixed"]])
    elif command == "batch":
        args = ["distance", *map(str, files), "-j", "1", "-q", "--label-pattern", "^([a-z])"]
        args += ["--skip-bad"] if rng.random() < 0.5 else []
        args += rng.choice([["--json"], ["--csv"], ["-o", out + ".json"], ["--jsonl", out + ".jsonl", "--json"]])
        args += rng.choice([[], ["--match", "auto"], ["--geometry", "rotations"]])
    elif command == "align":
        args = ["align", a, b, "-o", out + ".bvh"] + rng.choice([[], ["--warp", out + ".json"], ["--json"]])
    elif command == "concat":
        args = ["concat", a, b, "-o", out + ".bvh", "--report", out + ".json"]
        args += rng.choice([[], ["--transition", "0.1"], ["--root", "keep"]])
    elif command == "close":
        args = ["close", a, "-o", out + ".bvh", "--report", out + ".json", "--max-iterations", "300"]
    elif command == "blend":
        weight = rng.choice(["0", "0.5", "1", f"{rng.random():.3f}"])
        args = ["blend", a, b, "-w", weight, "-o", out + ".bvh"]
    elif command == "render":
        args = ["render", a, "-o", out + rng.choice([".png", ".gif"]), "--size", "64x48", "--frames", "0:3"]
    elif command == "cycles":
        args = ["cycles", a] + rng.choice(
            [[], ["--json"], ["--csv"], ["-o", out + ".json"], ["--write", out + "_cycles"]]
        )
    elif command == "search":
        args = ["search", a, b, "-k", str(rng.choice([1, 2, 5])), "-j", "1"]
        args += rng.choice([["--json"], ["--csv"], ["--json", "--warp"], ["--write", out + "_matches"], []])
        args += rng.choice([[], [], ["--min-length", "0.1"], ["--no-prune"], ["--geometry", "rotations"]])
    elif command == "mean":
        args = ["mean", *map(str, files), "-o", out + ".bvh", "--report", out + ".json", "--max-iterations", "4"]
        args += rng.choice([[], ["--no-footplants"], ["--keep-last"], ["--geometry", "rotations"]])
    elif command == "modes":
        args = ["modes", *map(str, files), "-o", out + "_modes", "--report", out + ".json", "--max-iterations", "4"]
        args += rng.choice([[], ["--no-footplants"], ["--keep-last"]])
        args += ["-k", rng.choice(["1", "1", "1", "3"])]  # each mode is four motions to write: mostly one
    elif command == "index":
        args = ["index", *map(str, files), "-o", out + ".msi", "-j", "1"] + rng.choice([[], ["--skip-bad"]])
    else:  # query: files[0] is the index (mutated or not), files[1] the clip
        args = ["query", str(files[0]), str(files[1]), "--top", "2", "-j", "1"]
        args += rng.choice([["--json"], ["-o", out + ".json"], []])
    if rng.random() < 0.08:  # a hostile option value instead of a hostile file
        numeric = {
            "info": None,
            "convert": ["--fps"],
            "contacts": None,
            "distance": ["--translation-weight", "--cutoff", "--analysis-rate"],
            "batch": ["--cutoff", "--analysis-rate"],
            "align": ["--translation-weight", "--cutoff"],
            "concat": ["--transition"],
            "close": ["--tolerance"],
            "blend": ["--fps", "-w"],
            "render": ["--fps"],
            "cycles": None,
            "search": ["--min-length", "--max-length", "--overlap"],
            "mean": ["--tolerance", "--gradient-tolerance"],
            "modes": ["--tolerance"],
            "index": ["--cutoff", "--analysis-rate"],
            "query": None,
        }[command]
        if numeric:
            args += [rng.choice(numeric), rng.choice(_NASTY_OPTIONS)]
    return args


class Hang(BaseException):
    """A case that outlived its alarm (BaseException: the CLI's own error handling does not swallow it)."""


def _alarm(signum, frame):
    raise Hang


@dataclass
class Summary:
    """What the cases of one command gave."""

    command: str
    cases: int = 0
    codes: Counter = field(default_factory=Counter)
    tracebacks: int = 0
    hangs: int = 0
    unsound: int = 0
    seconds: float = 0.0
    failures: list[str] = field(default_factory=list)

    @property
    def unexpected_codes(self) -> dict[int, int]:
        return {
            code: n for code, n in self.codes.items() if code not in ALLOWED and code != WROTE_ANYWAY.get(self.command)
        }

    @property
    def ok(self) -> bool:
        return not (self.tracebacks or self.hangs or self.unsound or self.unexpected_codes)


def _strict_json(text: str):
    def refuse(name):
        raise ValueError(f"{name} in JSON")

    return json.loads(text, parse_constant=refuse)


def _check_outputs(command: str, args: list[str], stdout: str, source: Path) -> str | None:
    """What is wrong with a successful case's outputs, or None."""
    if "--json" in args:
        _strict_json(stdout)
    if "--csv" in args and "-o" not in args and re.search(r"nan|inf", stdout, re.IGNORECASE):
        return "non-finite number in the CSV on stdout"
    named = ("-o", "--report", "--warp", "--jsonl", "--write")
    outputs = [Path(args[k + 1]) for k, a in enumerate(args[:-1]) if a in named and not args[k + 1].startswith("-")]
    for folder in [path for path in outputs if path.is_dir()]:
        outputs += sorted(folder.glob("*.bvh"))
    for path in outputs:
        if not path.exists():
            return f"{path.name} was not written"
        if path.suffix == ".json":
            _strict_json(path.read_text())
        elif path.suffix == ".jsonl":
            for line in path.read_text().splitlines():
                _strict_json(line)
        elif path.suffix == ".csv":
            if re.search(r"nan|inf", path.read_text(), re.IGNORECASE):
                return "non-finite number in the CSV"
        elif path.suffix == ".msi":
            load_index(path)
        elif path.suffix == ".bvh":
            written = read_bvh(path, warnings=[])
            if command == "convert" and "--frames" not in args:
                original = read_bvh(source, warnings=[])
                if not np.array_equal(written.channel_values.view(np.int64), original.channel_values.view(np.int64)):
                    return "convert changed the values"
    return None


def _mutated_index(data: bytes, rng: random.Random) -> bytes:
    """An index file (a zip) truncated, with bytes flipped, or with bytes inserted."""
    position = rng.randrange(len(data))
    kind = rng.choice(["truncate", "flip", "insert"])
    if kind == "truncate":
        return data[:position]
    if kind == "flip":
        flipped = bytes(b ^ rng.randrange(1, 256) for b in data[position : position + rng.randrange(1, 9)])
        return data[:position] + flipped + data[position + len(flipped) :]
    return data[:position] + bytes(rng.randrange(256) for _ in range(rng.randrange(1, 9))) + data[position:]


def make_case(command: str, case: int, seed: int, bases: list[_Base], folder: Path) -> tuple[list[str], Path, str]:
    """Write case ``case`` of ``command`` into ``folder`` (emptied first): its arguments, the mutated file, and a
    description that names the seed, the base file and the mutations."""
    rng = random.Random(f"{seed}/{command}/{case}")
    base = rng.choice(bases)
    count = rng.randrange(8, 33)
    start = rng.randrange(max(1, len(base.rows) - count))
    data, mutations = base.cut(start, count), []
    rows_only = rng.random() < 0.4  # often only the MOTION block: the skeleton survives, the maths runs
    for _ in range(rng.choice([1, 1, 2, 3])):
        if rows_only:
            cut = len(base.head)
            rows, what = _mutate(data[cut:], rng)
            data, what = data[:cut] + rows, f"{what} (in MOTION)"
        else:
            data, what = _mutate(data, rng)
        mutations.append(what)
    for stale in folder.iterdir():
        shutil.rmtree(stale) if stale.is_dir() else stale.unlink()
    mutated = folder / "mutated.bvh"
    mutated.write_bytes(data)
    partner = folder / "partner.bvh"
    partner.write_bytes(base.cut(rng.randrange(max(1, len(base.rows) - 40)), rng.randrange(10, 40)))
    pair = command in ("distance", "blend", "batch", "align", "concat", "search", "mean", "modes", "index")
    files = [mutated, partner] if not pair or rng.random() < 0.7 else [partner, mutated]
    if command in SETS:  # a third motion, of the partner's skeleton
        files.append(folder / "third.bvh")
        files[-1].write_bytes(base.cut(rng.randrange(max(1, len(base.rows) - 40)), rng.randrange(10, 40)))
    if command == "query":  # an index of the two others, queried with the mutated clip; or the index mutated
        index = folder / "library.msi"
        build_index(files[1:], index, jobs=1, warnings=[])
        files = [index, mutated]
        if rng.random() < 0.25:
            files = [folder / "mutated.msi", partner]
            files[0].write_bytes(_mutated_index(index.read_bytes(), rng))
            mutations.append("the index file mutated")
    args = _arguments(command, files, folder, rng)
    if "--write" in args:  # the folder --write fills must exist (a missing one is exit 73, tested elsewhere)
        Path(args[args.index("--write") + 1]).mkdir()
    return args, mutated, f"{command} case {case} (seed {seed}, {base.name}, {'; '.join(mutations)}): {' '.join(args)}"


def run_cases(command: str, cases: int, seed: int = 13, progress=None, first: int = 0) -> Summary:
    """Run ``cases`` fuzz cases of ``command`` from case number ``first``, seeded (the same seed gives the same
    cases)."""
    bases = [_split(path) for path in base_files()]
    summary = Summary(command)
    runner = CliRunner()
    folder = Path(tempfile.mkdtemp(prefix=f"mocapshape-fuzz-{command}-"))
    previous = signal.signal(signal.SIGALRM, _alarm)
    started = time.perf_counter()
    try:
        for case in range(first, first + cases):
            args, mutated, where = make_case(command, case, seed, bases, folder)
            signal.alarm(CASE_SECONDS)
            try:
                result = runner.invoke(cli, args)
                problem = None
                if result.exception is not None and not isinstance(result.exception, SystemExit):
                    summary.tracebacks += 1
                    problem = f"traceback {type(result.exception).__name__}: {result.exception}"
                elif "Traceback" in result.stderr:
                    summary.tracebacks += 1
                    problem = "traceback printed"
                elif result.exit_code == 0 or (
                    result.exit_code == WROTE_ANYWAY.get(command) and (command == "close" or "--keep-last" in args)
                ):
                    try:
                        unsound = _check_outputs(command, args, result.stdout, mutated)
                    except (ValueError, OSError) as error:
                        unsound = f"output cannot be read back: {error}"
                    if unsound:
                        summary.unsound += 1
                        problem = unsound
                signal.alarm(0)
            except Hang:
                summary.hangs += 1
                summary.codes["hang"] += 1
                problem = f"hang (over {CASE_SECONDS} s)"
            else:
                summary.codes[result.exit_code] += 1
                allowed = result.exit_code in ALLOWED or result.exit_code == WROTE_ANYWAY.get(command)
                if not allowed and problem is None:
                    problem = f"exit {result.exit_code}: {result.stderr.strip()[-300:]}"
            finally:
                signal.alarm(0)
            summary.cases += 1
            if problem and len(summary.failures) < 20:
                summary.failures.append(f"{where}\n    -> {problem}")
            if progress:
                progress(summary)
    finally:
        signal.signal(signal.SIGALRM, previous)
        summary.seconds = time.perf_counter() - started
        shutil.rmtree(folder, ignore_errors=True)
    return summary

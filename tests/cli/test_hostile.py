"""Hostile use, one test per row of issue 13: each gets one line on stderr, its documented exit code, no traceback,
no hang and no partial or clobbered output.

In-process through click's CliRunner wherever it can show the behaviour; subprocesses only where the process itself
is the subject: an unwritable numba cache (import time), stdout on a full device, a full disk, kill -9 and SIGTERM.
"""

import json
import os
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from mocapshape.cli.common import stdout_console
from mocapshape.io.bvh import read_bvh
from mocapshape.limits import MAX_FRAMES

from conftest import FIXTURES, ROOT, TINY_BVH, deep_chain, run_cli

WALK = FIXTURES / "cmu_131_01_walk.bvh"
HOP = FIXTURES / "cmu_131_03_hop.bvh"
PYTHON = sys.executable


def one_error_line(result, code: int, *parts: str) -> str:
    """The result exited with ``code`` through a mocapshape error: one 'Error:' line holding ``parts``."""
    assert result.exit_code == code, (result.exit_code, result.stderr, result.exception)
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    errors = [line for line in result.stderr.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1, result.stderr
    assert "Traceback" not in result.stderr
    for part in parts:
        assert part in errors[0], (part, errors[0])
    return errors[0]


def short_clip(tmp_path: Path, name: str = "clip.bvh", frames: int = 40, source: Path = WALK) -> Path:
    """A copy of a fixture cut to ``frames`` frames (quick to compare, blend and close)."""
    text = source.read_text()
    head, rows = text.split("MOTION\n", 1)
    lines = rows.splitlines()
    body = [line for line in lines[2:] if line.strip()][1 : frames + 1]  # drop the T-pose frame 0
    path = tmp_path / name
    path.write_text(head + f"MOTION\nFrames: {frames}\n{lines[1]}\n" + "\n".join(body) + "\n")
    return path


def strict_json(text: str):
    def refuse(name):
        raise ValueError(f"{name} is not JSON")

    return json.loads(text, parse_constant=refuse)


def can_write_in(folder: Path) -> bool:
    try:
        handle, probe = tempfile.mkstemp(dir=folder)
    except OSError:
        return False
    os.close(handle)
    os.unlink(probe)
    return True


@pytest.fixture
def unwritable_folder(tmp_path):
    """A folder this process cannot create files in: a read-only folder, or for root (who writes anywhere) /sys."""
    folder = tmp_path / "read_only"
    folder.mkdir()
    folder.chmod(0o555)
    if not can_write_in(folder):
        yield folder
    elif Path("/sys").is_dir() and not can_write_in(Path("/sys")):
        yield Path("/sys")
    else:
        pytest.skip("no folder this process cannot write in")
    folder.chmod(0o755)


def mocapshape_process(*args, **kwargs) -> subprocess.CompletedProcess:
    streams = {"stdout": subprocess.PIPE, "stderr": subprocess.PIPE, **kwargs}
    return subprocess.run([PYTHON, "-m", "mocapshape", *map(str, args)], text=True, timeout=300, **streams)


# 1 ---------------------------------------------------------------------------------------------------------------


def test_row01_any_command_works_without_a_writable_numba_cache_or_home():
    """The package copied to a read-only folder, HOME and NUMBA_CACHE_DIR unwritable (as another user when run as
    root): --help and a distance (which compiles the kernels) work, and print nothing on stderr."""
    as_user: list[str] = []
    if os.geteuid() == 0:  # root writes anywhere: run as nobody (uid 65534) through util-linux's setpriv
        if not shutil.which("setpriv"):
            pytest.skip("running as root without setpriv to drop to an unprivileged user")
        as_user = ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"]
    base = Path(tempfile.mkdtemp(prefix="mocapshape-readonly-"))
    try:
        home, cache, install = base / "home", base / "numba_cache", base / "install"
        for folder in (home, cache, install):
            folder.mkdir()
        shutil.copytree(ROOT / "mocapshape", install / "mocapshape", ignore=shutil.ignore_patterns("__pycache__"))
        clips = base / "clips"
        clips.mkdir()
        a, b = short_clip(clips, "a.bvh"), short_clip(clips, "b.bvh", source=HOP)
        for path in [base, *base.rglob("*")]:
            path.chmod(0o555 if path.is_dir() else 0o444)
        environment = {
            **os.environ,
            "HOME": str(home),
            "NUMBA_CACHE_DIR": str(cache),
            "PYTHONPATH": str(install),
            "XDG_CACHE_HOME": str(home / ".cache"),
        }
        environment.pop("MPLCONFIGDIR", None)

        def run(*args):
            return subprocess.run(
                [*as_user, PYTHON, *args], capture_output=True, text=True, timeout=300, env=environment, cwd=base
            )

        # the premise: nothing there can be written, so numba's own cache=True has no place to go
        probe = run("-c", f"open({str(install / 'mocapshape' / 'probe')!r}, 'w')")
        assert probe.returncode != 0 and "Permission denied" in probe.stderr
        where = run("-c", "import mocapshape, sys; sys.stdout.write(mocapshape.__file__)")
        assert where.stdout.startswith(str(install)), where.stderr
        for args in (["--help"], ["distance", a, b, "--json"], ["info", "--json", a]):
            completed = run("-m", "mocapshape", *map(str, args))
            assert completed.returncode == 0, completed.stderr
            assert completed.stderr == "", completed.stderr
        assert strict_json(completed.stdout)[0]["frames"] == 40
    finally:
        for path in [base, *base.rglob("*")]:
            if path.is_dir():
                path.chmod(0o755)
        shutil.rmtree(base)


# 2 ---------------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("frame_time", ["1e308", "1e-320", "0.0000001", "11", "inf"])
def test_row02_absurd_frame_times_are_refused_by_every_command(tmp_path, frame_time):
    clip = short_clip(tmp_path)
    bad = tmp_path / "bad_time.bvh"
    bad.write_text(clip.read_text().replace("Frame Time: .0083333", f"Frame Time: {frame_time}"))
    for args in (
        ["info", "--json", bad],
        ["convert", bad, "-o", tmp_path / "x.csv"],
        ["render", bad, "-o", tmp_path / "x.gif"],
        ["blend", bad, clip, "-o", tmp_path / "x.bvh"],
    ):
        result = run_cli(*args)
        code = 65
        if args[0] == "info":  # info reports each file; its JSON stays valid
            assert strict_json(result.stdout)[0]["error"]
        one_error_line(result, code, f"{bad}:", "Frame Time:" if frame_time != "inf" else "positive number")
    assert not list(tmp_path.glob("x.*"))


def test_row02_json_is_strict_and_csv_finite_for_the_extreme_accepted_frame_times(tmp_path):
    clip = short_clip(tmp_path)
    for frame_time in ("1e-6", "10"):
        path = tmp_path / f"t{frame_time}.bvh"
        path.write_text(clip.read_text().replace("Frame Time: .0083333", f"Frame Time: {frame_time}"))
        report = strict_json(run_cli("info", "--json", path).stdout)[0]
        assert np.isfinite([report["fps"], report["duration"]]).all()
        assert run_cli("convert", path, "-o", tmp_path / "p.csv").exit_code == 0
        table = np.loadtxt(tmp_path / "p.csv", delimiter=",", skiprows=1)
        assert np.isfinite(table).all()


# 3, 4 ------------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "args",
    [
        ["blend", WALK, HOP, "-w", "nan", "-o", "x.bvh"],
        ["blend", WALK, HOP, "-w", "inf", "-o", "x.bvh"],
        ["blend", WALK, HOP, "--fps", "nan", "-o", "x.bvh"],
        ["blend", WALK, HOP, "--fps", "0", "-o", "x.bvh"],
        ["render", WALK, "--fps", "nan", "-o", "x.gif"],
        ["render", WALK, "--fps", "-inf", "-o", "x.gif"],
        ["distance", WALK, HOP, "--translation-weight", "nan"],
        ["distance", WALK, HOP, "--analysis-rate", "inf"],
        ["distance", WALK, HOP, "--analysis-rate", "1e300"],
        ["distance", WALK, HOP, "--cutoff", "NaN"],
        ["close", WALK, "-o", "x.bvh", "--tolerance", "nan"],
        ["align", WALK, HOP, "-o", "x.bvh", "--translation-weight", "Infinity"],
    ],
    ids=lambda a: " ".join(map(str, a[3:] if a[0] != "close" else a[2:])),
)
def test_row03_row04_nan_and_inf_option_values_are_usage_errors(args, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = run_cli(*args)
    line = one_error_line(result, 2, "Invalid value")
    assert "finite" in line or "out of range" in line
    assert list(tmp_path.iterdir()) == []


# 5 ---------------------------------------------------------------------------------------------------------------


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
@pytest.mark.parametrize(
    "args",
    [
        ["convert", WALK, "-o", "-"],
        ["info", WALK],
        ["info", "--json", WALK],
        ["distance", WALK, HOP, "--json", "--frames", "1:200"],
        ["distance", WALK, HOP, "--frames", "1:200"],
    ],
    ids=["convert -o -", "info", "info --json", "distance --json", "distance tables"],
)
def test_row05_stdout_on_a_full_device_is_exit_73(args):
    with open("/dev/full", "w") as full:
        completed = subprocess.run(
            [PYTHON, "-m", "mocapshape", *map(str, args)],
            stdout=full,
            stderr=subprocess.PIPE,
            text=True,
            timeout=300,
        )
    assert completed.returncode == 73, completed.stderr
    assert completed.stderr == "Error: stdout: cannot write (No space left on device)\n"


def test_row05_a_closed_pipe_on_stdout_ends_quietly():  # issue 24: as coreutils under head, not exit 73
    with pytest.raises(BrokenPipeError):
        stdout_console().on_broken_pipe()


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_row05_a_full_disk_under_the_pair_log_is_exit_73(tmp_path):
    clips = [short_clip(tmp_path, f"c{k}.bvh", frames=20 + k) for k in range(3)]
    result = run_cli("distance", *clips, "--jsonl", "/dev/full", "-j", "1", "-q", "-o", tmp_path / "r.json")
    one_error_line(result, 73, "/dev/full: cannot write the pair log (No space left on device)")
    assert not (tmp_path / "r.json").exists()


# 6 ---------------------------------------------------------------------------------------------------------------


def test_row06_a_symlink_loop_as_input_is_exit_66(tmp_path):
    (tmp_path / "a.bvh").symlink_to(tmp_path / "b.bvh")
    (tmp_path / "b.bvh").symlink_to(tmp_path / "a.bvh")
    clip = short_clip(tmp_path)
    for args in (["info", tmp_path / "a.bvh"], ["distance", tmp_path / "a.bvh", clip], ["convert", clip, "-o", "-"]):
        if args[0] == "convert":  # an output over the loop: a link is not a regular file, never replaced (issue 24)
            result = run_cli("convert", clip, "-o", tmp_path / "a.bvh")
            one_error_line(result, 73, f"{tmp_path / 'a.bvh'}: cannot write, a loop of symbolic links")
            assert (tmp_path / "a.bvh").is_symlink()
            continue
        one_error_line(run_cli(*args), 66, f"{tmp_path / 'a.bvh'}: cannot read, a loop of symbolic links")


def test_row06_a_glob_through_looping_symlinks_ends_and_gives_each_file_once(tmp_path):
    library = tmp_path / "lib"
    (library / "sub").mkdir(parents=True)
    short_clip(library, "a.bvh", frames=20)
    short_clip(library / "sub", "b.bvh", frames=21)
    (library / "sub" / "up").symlink_to("..")  # lib/sub/up -> lib: a loop
    (library / "sub" / "again").symlink_to("../sub")  # a second loop: plain glob would double at every level
    os.link(library / "a.bvh", library / "sub" / "hard.bvh")  # the same file under another name

    def hang(signum, frame):
        raise TimeoutError("the glob did not end")

    previous = signal.signal(signal.SIGALRM, hang)  # a hang fails the test instead of blocking the run
    signal.alarm(60)
    try:
        result = run_cli("distance", f"{library}/**/*.bvh", "-j", "1", "-q", "--json")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    assert result.exit_code == 0, result.stderr
    files = strict_json(result.stdout)["files"]
    assert files == [str(library / "a.bvh"), str(library / "sub" / "b.bvh")]


# 7 ---------------------------------------------------------------------------------------------------------------


@pytest.fixture
def logged_run(tmp_path):
    clips = [short_clip(tmp_path, f"c{k}.bvh", frames=20 + 3 * k) for k in range(3)]
    log = tmp_path / "pairs.jsonl"
    args = ["distance", *clips, "--jsonl", log, "-j", "1", "-q"]
    result = run_cli(*args, "-o", tmp_path / "whole.json")
    assert result.exit_code == 0, result.stderr
    return args, log, log.read_bytes().split(b"\n"), tmp_path


@pytest.mark.parametrize(
    "change, problem",
    [
        (lambda row: {**row, "i": "x"}, "pair indices must be whole numbers"),
        (lambda row: {**row, "j": 7}, "is not a pair of this run's 3 files"),
        (lambda row: {**row, "i": True}, "pair indices must be whole numbers"),
        (lambda row: {**row, "distance": -3.0}, "distances cannot be negative"),
        (lambda row: {**row, "distance": "1.0"}, "distance must be a finite number"),
        (lambda row: {**row, "fallback": 0}, "fallback must be true or false"),
        (lambda row: {**row, "a": "elsewhere.bvh"}, "names other files"),
        (lambda row: [row], "not a pair row"),
        (lambda row: json.dumps(row).replace('"distance": 0.0', '"distance": NaN'), "NaN is not a JSON number"),
        (lambda row: json.dumps(row).replace('"distance": 0.0', '"distance": 1e999'), "distance must be a finite"),
        (lambda row: b"\xff\xfe" + json.dumps(row).encode(), "not UTF-8 text"),
    ],
    ids=["type", "range", "bool", "negative", "string", "fallback", "names", "array", "nan", "1e999", "utf8"],
)
def test_row07_a_corrupt_resume_log_line_is_refused_naming_it(logged_run, change, problem):
    args, log, lines, tmp_path = logged_run
    row = json.loads(lines[1])
    row["distance"] = 0.0
    bad = change(row)
    bad = bad if isinstance(bad, bytes) else (bad if isinstance(bad, str) else json.dumps(bad)).encode()
    log.write_bytes(b"\n".join([lines[0], bad, *lines[2:]]))  # a bad line in the middle of the log
    before = log.read_bytes()
    result = run_cli(*args, "--resume", "-o", tmp_path / "resumed.json")
    one_error_line(result, 65, f"{log}:2:", problem, "delete the line")
    assert not (tmp_path / "resumed.json").exists() and log.read_bytes() == before


def test_row07_a_cut_last_line_is_what_an_interrupted_run_leaves_and_resumes(logged_run):
    args, log, lines, tmp_path = logged_run
    log.write_bytes(b"\n".join(lines[:2]) + b"\n" + lines[2][:25])
    result = run_cli(*args, "--resume", "-o", tmp_path / "resumed.json")
    assert result.exit_code == 0, result.stderr
    assert (tmp_path / "resumed.json").read_bytes() == (tmp_path / "whole.json").read_bytes()
    assert all(strict_json(line) for line in log.read_text().splitlines())  # the cut line was dropped


# 8 ---------------------------------------------------------------------------------------------------------------


def test_row08_corrupt_cache_entries_are_recomputed_with_a_warning(tmp_path):
    clips = [short_clip(tmp_path, f"c{k}.bvh", frames=20 + 3 * k) for k in range(2)]
    cache = tmp_path / "cache"
    base = ["distance", *clips, "-j", "1", "-q", "--json", "--cache", cache]
    first = run_cli(*base)
    assert first.exit_code == 0, first.stderr
    entries = sorted(cache.glob("*.npz"))
    assert len(entries) == 2
    good = entries[0].read_bytes()
    wrong_shape, other_key = tmp_path / "wrong.npz", tmp_path / "other.npz"
    np.savez(wrong_shape, key=np.array(entries[0].stem), q=np.zeros((3, 2)), anchors=np.zeros((1, 3)))
    np.savez(other_key, key=np.array("0" * 32), q=np.zeros((3, 2)), anchors=np.zeros((1, 3)))
    for damage, problem in (
        (good[:100], "cannot be read (BadZipFile)"),
        (b"garbage\n", "cannot be read"),
        (wrong_shape.read_bytes(), "holds SRV of type float64 and shape (3, 2)"),
        (other_key.read_bytes(), "was written for another file or settings"),
    ):
        entries[0].write_bytes(damage)
        result = run_cli(*base)
        assert result.exit_code == 0, result.stderr
        assert f"warning: {entries[0]}: cache entry {problem}" in result.stderr and "; recomputed" in result.stderr
        assert result.stdout == first.stdout
        assert entries[0].read_bytes() != damage  # replaced by a good entry
    assert sorted(cache.iterdir()) == entries  # no temporary files


def test_row08_a_full_disk_for_the_cache_is_exit_73_without_temporary_files(tmp_path):
    """RLIMIT_FSIZE makes every file write past 1 kB fail with EFBIG, as a full disk fails it."""
    resource = pytest.importorskip("resource")
    clips = [short_clip(tmp_path, f"c{k}.bvh", frames=20 + 3 * k) for k in range(2)]
    cache = tmp_path / "cache"

    def small_files():
        resource.setrlimit(resource.RLIMIT_FSIZE, (1024, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))

    completed = subprocess.run(
        [PYTHON, "-m", "mocapshape", "distance", *map(str, clips), "-j", "1", "-q", "--cache", str(cache)],
        capture_output=True,
        text=True,
        timeout=300,
        preexec_fn=small_files,
    )
    assert completed.returncode == 73, completed.stderr
    assert completed.stderr == f"Error: {cache}: cannot write the cache (File too large)\n"
    assert list(cache.iterdir()) == []


# 9 ---------------------------------------------------------------------------------------------------------------


def test_row09_no_output_is_an_input_or_another_output(tmp_path):
    a, b = short_clip(tmp_path, "a.bvh", frames=20), short_clip(tmp_path, "b.bvh", frames=24)
    listing, weights = tmp_path / "list.csv", tmp_path / "weights.json"
    listing.write_text(f"{a}\n{b}\n")
    weights.write_text('{"Hips": 1}')
    (tmp_path / "link.bvh").symlink_to(a)
    os.link(b, tmp_path / "hard.bvh")
    pairs = tmp_path / "p.json"
    cases = [
        (["distance", "--list", listing, "-o", listing], f"{listing}: would overwrite an input file"),
        (["distance", a, b, "--joint-weights", weights, "-o", weights], f"{weights}: would overwrite an input"),
        (["distance", a, b, "--jsonl", pairs, "-o", pairs], f"{pairs}: is also another output of this run"),
        (["close", a, "-o", tmp_path / "x", "--report", tmp_path / "x"], "is also another output"),
        (["convert", a, "-o", tmp_path / "link.bvh"], f"would overwrite an input file ({a})"),
        (["convert", b, "-o", tmp_path / "hard.bvh"], f"would overwrite an input file ({b})"),
        (["align", a, b, "-o", tmp_path / "o", "--warp", tmp_path / "o"], "is also another output"),
        (
            ["blend", a, b, "-w", "0.1", "-w", "0.1000001", "-o", tmp_path / "bl_{w}.bvh"],
            f"{tmp_path / 'bl_0.1.bvh'}: is the output of both -w 0.1 and -w 0.1000001",
        ),
    ]
    before = {path: path.read_bytes() for path in tmp_path.iterdir() if path.is_file()}
    for args, message in cases:
        one_error_line(run_cli(*args), 73, message)
    after = {path: path.read_bytes() for path in tmp_path.iterdir() if path.is_file()}
    assert after == before  # nothing written, nothing overwritten
    assert "two outputs would go to stdout" in run_cli("close", a, "-o", "-", "--report", "-").stderr


# 10 --------------------------------------------------------------------------------------------------------------


def test_row10_frame_counts_and_input_sizes_are_bounded(tmp_path):
    clip = short_clip(tmp_path)
    result = run_cli("blend", clip, clip, "--frame-count", "100000000", "-o", tmp_path / "x.bvh")
    one_error_line(result, 2, "--frame-count", f"2<=x<={MAX_FRAMES}")
    assert f"2 to {MAX_FRAMES:,}" in run_cli("blend", "--help").stdout
    if Path("/dev/zero").exists():
        one_error_line(run_cli("info", "/dev/zero"), 66, "/dev/zero: is a device, not a BVH file")
    huge = tmp_path / "huge.bvh"
    with open(huge, "wb") as stream:  # a sparse file just over the limit: its size is refused before reading
        stream.truncate((1 << 30) + 1)
    one_error_line(run_cli("info", huge), 65, f"{huge}: 1,073,741,825 bytes, more than the limit of 1 GiB")


# 11 --------------------------------------------------------------------------------------------------------------


def children_of(pid: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.append(int(entry.name))
    return found


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads processes from /proc (Linux)")
def test_row11_batch_workers_die_with_a_killed_parent(tmp_path):
    library = tmp_path / "library"
    library.mkdir()
    for k in range(40):  # 780 pairs: many seconds of work on two workers
        (library / f"clip{k:02d}.bvh").write_bytes(WALK.read_bytes())
    log = tmp_path / "pairs.jsonl"
    process = subprocess.Popen(
        [PYTHON, "-m", "mocapshape", "distance", str(library), "-j", "2", "-q", "--json", "--jsonl", str(log)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and process.poll() is None:  # until pairs are done: the pair workers
            if log.exists() and log.read_text().count("\n") >= 2:
                break
            time.sleep(0.05)
        workers = children_of(process.pid)
        assert process.poll() is None and len(workers) >= 2, "the batch never ran its two pair workers"
        assert all(alive(pid) for pid in workers)
        process.kill()
        process.wait()
        time.sleep(5.0)
        assert [pid for pid in workers if alive(pid)] == []
    finally:
        if process.poll() is None:
            process.kill()
        for pid in [*workers, *children_of(process.pid)]:  # no orphans left behind, even when the test fails
            if alive(pid):
                os.kill(pid, signal.SIGKILL)


# 12 --------------------------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_row12_sigterm_during_a_large_write_leaves_no_temporary_file(tmp_path):
    """A 40 MB BVH is converted; SIGTERM arrives while its temporary file exists (the write)."""
    text = WALK.read_text()
    head, rows = text.split("MOTION\n", 1)
    lines = rows.splitlines()
    body = "\n".join(line for line in lines[2:] if line.strip()) + "\n"
    copies = 60
    big = tmp_path / "big.bvh"
    big.write_text(head + f"MOTION\nFrames: {(len(lines) - 2) * copies}\n{lines[1]}\n" + body * copies)
    out_folder = tmp_path / "out"
    out_folder.mkdir()
    for _attempt in range(3):
        process = subprocess.Popen(
            [PYTHON, "-m", "mocapshape", "convert", str(big), "-o", str(out_folder / "copy.bvh")],
            stderr=subprocess.PIPE,
            text=True,
        )
        caught = False
        while process.poll() is None:
            if any(path.name.endswith(".tmp") for path in out_folder.iterdir()):
                process.send_signal(signal.SIGTERM)
                caught = True
                break
            time.sleep(0.001)
        _, errors = process.communicate(timeout=120)
        if caught:
            break
        (out_folder / "copy.bvh").unlink(missing_ok=True)
    assert caught, "the write was never seen in progress"
    assert process.returncode == 128 + signal.SIGTERM
    assert errors == "Error: terminated (SIGTERM); no partial output was left\n"
    left = [path.name for path in out_folder.iterdir()]
    assert left in ([], ["copy.bvh"])  # the signal may land just after the rename: then the copy is whole
    if left:
        assert read_bvh(out_folder / "copy.bvh").frame_count == (len(lines) - 2) * copies


# 13 --------------------------------------------------------------------------------------------------------------


def test_row13_close_checks_its_report_before_writing_the_motion(tmp_path, unwritable_folder):
    clip = short_clip(tmp_path)
    out = tmp_path / "loop.bvh"
    result = run_cli("close", clip, "-o", out, "--report", unwritable_folder / "report.json")
    one_error_line(result, 73, f"{unwritable_folder / 'report.json'}: cannot write in folder {unwritable_folder}")
    assert not out.exists()


# 14 --------------------------------------------------------------------------------------------------------------


def test_row14_close_refuses_fewer_than_three_frames(tmp_path):
    two = short_clip(tmp_path, "two.bvh", frames=2)
    out = tmp_path / "loop.bvh"
    one_error_line(run_cli("close", two, "-o", out), 65, f"{two}: closing a loop needs at least 3 frames, has 2")
    clip = short_clip(tmp_path)
    one_error_line(run_cli("close", clip, "--range", "5:7", "-o", out), 65, "needs at least 3 frames, has 2")
    assert not out.exists()


# 15 --------------------------------------------------------------------------------------------------------------


def test_row15_blend_weight_zero_gives_the_first_motion_bit_for_bit(tmp_path):
    text = short_clip(tmp_path, frames=30).read_text()
    head, rows = text.split("Frame Time: .0083333\n")
    first_row = rows.split("\n", 1)
    values = first_row[0].split()
    values[3], values[4], values[7] = "-0.0", "89.9684", "-0.0000"
    a = tmp_path / "a.bvh"
    a.write_text(head + "Frame Time: .0083333\n" + " ".join(values) + "\n" + first_row[1])
    b = short_clip(tmp_path, "b.bvh", frames=25, source=HOP)
    source = read_bvh(a)
    for extra in ([], ["--frame-count", "30"], ["--no-align"], ["--geometry", "directions"], ["-w", "0.5"]):
        out = tmp_path / ("b_{w}.bvh" if "-w" in extra else "b_0.bvh")
        result = run_cli("blend", a, b, "-w", "0", *extra, "-o", out, "--force")
        assert result.exit_code == 0, result.stderr
        written = (tmp_path / "b_0.bvh").read_text()
        assert " -0.0 89.9684 " in written
        blended = read_bvh(tmp_path / "b_0.bvh")
        assert blended.frame_time == source.frame_time
        assert np.array_equal(blended.channel_values.view(np.int64), source.channel_values.view(np.int64))


# 16 --------------------------------------------------------------------------------------------------------------


def test_row16_cr_only_line_endings_are_read(tmp_path):
    clip = short_clip(tmp_path)
    old_mac = tmp_path / "old_mac.bvh"
    old_mac.write_bytes(clip.read_bytes().replace(b"\n", b"\r"))
    result = run_cli("info", "--json", old_mac)
    assert result.exit_code == 0, result.stderr
    assert strict_json(result.stdout)[0]["frames"] == 40
    assert np.array_equal(read_bvh(old_mac).channel_values, read_bvh(clip).channel_values)
    broken = tmp_path / "broken_mac.bvh"
    broken.write_bytes(clip.read_bytes().replace(b"\n", b"\r").replace(b"\rMOTION\r", b"\rMOTON\r"))
    one_error_line(run_cli("info", broken), 65, f"{broken}:")


def test_row16_utf8_in_a_row_is_shown_as_written(tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text(TINY_BVH.replace("1 90 0 10 0 0 5 0 0", "1 90 0 héllo 0 0 5 0 0"), encoding="utf-8")
    one_error_line(run_cli("info", bad), 65, f"{bad}:20: 'héllo' is not a number")
    latin = tmp_path / "latin.bvh"
    latin.write_bytes(TINY_BVH.replace("1 90 0 10", "1 90 0 caf\xe9").encode("latin-1"))
    one_error_line(run_cli("info", latin), 65, f"{latin}:20: 'café' is not a number")


def test_row16_range_errors_name_the_file(tmp_path):
    clip = short_clip(tmp_path)
    one_error_line(run_cli("render", clip, "--frames", "50:60", "-o", tmp_path / "x.gif"), 65, f"{clip}: frame range")
    other = short_clip(tmp_path, "other.bvh", frames=60)
    one_error_line(run_cli("distance", other, clip, "--frames", "45:"), 65, f"{clip}: frame range 45: of a 40-frame")


def test_row16_a_bad_file_named_twice_is_reported_once(tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text(TINY_BVH.replace("1 90 0 10 0 0 5 0 0", "1 90"))
    line = one_error_line(run_cli("distance", bad, bad), 65, f"{bad}:20:", "(named 2 times)")
    assert line.count(str(bad)) == 1


def test_row16_skip_bad_keeps_the_skeleton_most_files_share(tmp_path):
    odd = tmp_path / "a_odd.bvh"
    odd.write_text(TINY_BVH)
    good = [short_clip(tmp_path, f"b{k}.bvh", frames=20 + k) for k in range(3)]
    result = run_cli("distance", odd, *good, "--skip-bad", "-j", "1", "-q", "--json")
    assert result.exit_code == 0, result.stderr
    report = strict_json(result.stdout)
    assert report["files"] == [str(p) for p in good]
    assert [s["file"] for s in report["skipped"]] == [str(odd)]
    assert f"skipped: {odd}: its joints do not match those of {good[0]} (the skeleton of 3 of the 4 inputs read)" in (
        result.stderr
    )
    one_error_line(
        run_cli("distance", odd, *good), 65, f"{odd}: its joints do not match those of", "the skeleton of 3 of the 4"
    )


# 17 --------------------------------------------------------------------------------------------------------------


def test_row17_deep_trees_are_written_in_size_linear_in_depth(tmp_path):
    sizes = {}
    for depth in (2000, 20000):
        source = tmp_path / f"deep{depth}.bvh"
        source.write_text(deep_chain(depth))
        out = tmp_path / f"out{depth}.bvh"
        started = time.perf_counter()
        result = run_cli("convert", source, "-o", out)
        assert result.exit_code == 0, result.stderr
        assert time.perf_counter() - started < 60
        sizes[depth] = out.stat().st_size
        again, original = read_bvh(out), read_bvh(source)
        assert again.skeleton.first_difference(original.skeleton) is None
        assert np.array_equal(again.channel_values, original.channel_values)
    assert sizes[20000] < 4 * (tmp_path / "deep20000.bvh").stat().st_size
    assert sizes[20000] < 11 * sizes[2000]  # linear: ten times the depth, about ten times the bytes
    deepest = max((len(line) - len(line.lstrip("\t")) for line in out.read_text().splitlines()), default=0)
    assert deepest <= 34


def test_help_texts_state_the_bounds():
    assert "Playback rate, 0.1 to 1,000,000" in run_cli("render", "--help").stdout
    assert "Hz, at most 1000" in run_cli("distance", "--help").stdout
    assert "at most 256" in run_cli("distance", "--help").stdout
    for command in ("info", "convert", "render"):
        text = " ".join(run_cli(command, "--help").stdout.split())
        assert "BVH files of at most 1 GiB, Frame Time 1e-06 to 10 s, values at most 1e+09 in magnitude" in text


# Issue 24 ---------------------------------------------------------------------------------------------------------
# One test (or more) per row of issue 24's table, named test_i24_<row>.


def device_node(folder: Path, name: str, kind: int, major: int, minor: int) -> Path:
    """A device node made in a temporary folder (never in /dev); the test is skipped where mknod is not allowed."""
    path = folder / name
    try:
        os.mknod(path, 0o666 | kind, os.makedev(major, minor))
    except (PermissionError, OSError) as error:
        pytest.skip(f"cannot make a device node here ({error.strerror}); needs root outside a restricted container")
    return path


def test_i24_output_onto_a_character_device_is_written_in_place(tmp_path):
    null = device_node(tmp_path, "null", stat.S_IFCHR, 1, 3)  # the null device, as /dev/null
    clip, other = short_clip(tmp_path, frames=30), short_clip(tmp_path, "hop.bvh", frames=30, source=HOP)
    for args in (
        ["convert", clip, "-o", null],
        ["convert", clip, "-o", null, "--map", "cmu-max"],
        ["blend", clip, other, "--no-footplants", "-o", null, "--report", null],
        ["contacts", clip, "-o", null],
        ["close", clip, "--whole", "-o", null, "--report", null, "--no-footplants", "--max-iterations", "5"],
    ):
        result = run_cli(*args)
        assert result.exit_code in (0, 1), result.stderr  # close may stop at its iteration limit (exit 1)
        assert stat.S_ISCHR(null.lstat().st_mode), args  # still the device, never replaced by a file
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.bvh", "hop.bvh", "null"]


def test_i24_block_devices_folders_sockets_and_link_loops_are_exit_73(tmp_path):
    import socket

    block = device_node(tmp_path, "block", stat.S_IFBLK, 7, 0)
    clip = short_clip(tmp_path, frames=20)
    sock = tmp_path / "sock"
    server = socket.socket(socket.AF_UNIX)
    server.bind(str(sock))
    try:
        for target, what in ((block, "is a block device"), (tmp_path, "is a folder"), (sock, "is a socket")):
            for args in (
                ["convert", clip, "-o", target],
                ["contacts", clip, "-o", target],
                ["distance", clip, clip, "--jsonl", target, "-q"],
                ["align", clip, clip, "-o", tmp_path / "x.bvh", "--warp", target],
            ):
                one_error_line(run_cli(*args), 73, f"{target}: {what}")
        assert stat.S_ISBLK(block.lstat().st_mode) and stat.S_ISSOCK(sock.lstat().st_mode)
    finally:
        server.close()
    assert not (tmp_path / "x.bvh").exists()


def test_i24_a_fifo_output_is_written_in_place(tmp_path):
    import threading

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    clip = short_clip(tmp_path, frames=20)
    received: list[bytes] = []
    reader = threading.Thread(target=lambda: received.append(fifo.read_bytes()), daemon=True)
    reader.start()
    result = run_cli("convert", clip, "-o", fifo)
    reader.join(60)
    assert result.exit_code == 0, result.stderr
    assert received and received[0].startswith(b"HIERARCHY") and stat.S_ISFIFO(fifo.lstat().st_mode)
    one_error_line(run_cli("distance", clip, clip, "--jsonl", fifo, "--resume", "-q"), 2, "must be a regular file")


def test_i24_a_link_to_a_file_is_followed_and_kept(tmp_path):
    clip = short_clip(tmp_path, frames=20)
    (tmp_path / "link.bvh").symlink_to("real.bvh")
    assert run_cli("convert", clip, "-o", tmp_path / "link.bvh").exit_code == 0
    assert (tmp_path / "link.bvh").is_symlink() and (tmp_path / "real.bvh").read_text().startswith("HIERARCHY")


def test_i24_a_cache_path_under_a_file_is_exit_73_before_any_work(tmp_path):
    clip = short_clip(tmp_path, frames=20)
    (tmp_path / "f").write_text("x")
    one_error_line(run_cli("distance", clip, clip, "--cache", tmp_path / "f" / "sub", "-q"), 73, "a part of the path")
    one_error_line(run_cli("distance", clip, clip, "--cache", tmp_path / "f", "-q"), 2, "is a file")


def test_i24_a_bad_label_regex_is_exit_2(tmp_path):
    clip = short_clip(tmp_path, frames=20)
    for pattern in ("[", "(?P<label", "a{2,1}"):
        one_error_line(run_cli("distance", clip, clip, "--label-pattern", pattern), 2, "is not a regular expression")


@pytest.mark.parametrize(
    "args",
    [
        ["info", WALK],
        ["convert", WALK, "-o", "-"],
        ["distance", WALK, HOP, "--frames", "1:100"],
    ],
    ids=["info", "convert -o -", "distance tables"],
)
def test_i24_a_closed_stdout_pipe_ends_quietly_with_exit_0(args):
    """The pipe's reading end is closed before the command writes (what `| head -1` does once it has its line)."""
    reading, writing = os.pipe()
    os.close(reading)
    try:
        completed = mocapshape_process(*args, stdout=writing)
    finally:
        os.close(writing)
    assert (completed.returncode, completed.stderr) == (0, "")


def test_i24_stdin_is_an_input_of_every_command_that_takes_one_file(tmp_path):
    clip = short_clip(tmp_path, frames=30)
    text = clip.read_bytes()

    def with_stdin(*args, data=text):
        from click.testing import CliRunner

        from mocapshape.cli import cli

        return CliRunner().invoke(cli, [str(a) for a in args], input=data)

    info = with_stdin("info", "--json", "-")
    assert info.exit_code == 0, info.stderr
    assert strict_json(info.stdout)[0]["frames"] == 30
    for args in (
        ["convert", "-", "-o", tmp_path / "c.bvh"],
        ["contacts", "-", "--json"],
        ["render", "-", "-o", tmp_path / "r.png", "--size", "64x64"],
        ["distance", "-", clip, "--json", "-q"],
        ["align", clip, "-", "-o", tmp_path / "a.bvh"],
        ["blend", "-", clip, "-o", tmp_path / "b.bvh", "--no-footplants"],
    ):
        result = with_stdin(*args)
        assert result.exit_code == 0, (args, result.stderr)
    assert read_bvh(tmp_path / "c.bvh").frame_count == 30
    one_error_line(with_stdin("info", "-", data=b"garbage\n"), 65, "stdin:1: expected 'HIERARCHY'")
    one_error_line(with_stdin("blend", "-", "-", "-o", tmp_path / "x.bvh"), 2, "can be read only once")
    one_error_line(with_stdin("distance", "-", clip, "--cache", tmp_path / "cache"), 2, "standard input")


@pytest.mark.parametrize(
    "args, kinds",
    [
        (["convert", WALK, "-o", "x.fbx"], ".bvh or .csv or .npz or .json"),
        (["convert", WALK, "-o", "x.txt", "--frames", "1:5"], ".bvh or .csv"),
        (["close", WALK, "-o", "x.csv"], ".bvh"),
        (["close", WALK, "-o", "x.bvh", "--report", "r.png"], ".json"),
        (["align", WALK, HOP, "-o", "x.bvh", "--plot", "p.jpg"], ".png"),
        (["blend", WALK, HOP, "-w", "0.2", "-w", "0.4", "-o", "b_{w}.fbx"], ".bvh"),
        (["distance", WALK, HOP, "-o", "r.txt"], ".json or .csv"),
        (["contacts", WALK, "-o", "c.xml"], ".json or .csv"),
        (["concat", WALK, HOP, "-o", "c.bvh", "--report", "r.csv"], ".json"),
        (["render", WALK, "-o", "x.jpg"], ".gif, .mp4 or .png"),
        (["render", WALK, "-o", "noext"], ".gif, .mp4 or .png"),
        (["render", WALK, HOP, "--compare", HOP, "-o", "x.png", "--size", "64x64"], "too small for 3 panels"),
    ],
    ids=lambda a: " ".join(map(str, a)) if isinstance(a, str) else a[0] + " " + str(a[-1]),
)
def test_i24_an_output_kind_the_command_cannot_write_is_exit_2(args, kinds, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    if args[0] == "render" and len(args) > 5:  # --compare takes its value: the SOURCE is WALK, then HOP twice
        args = ["render", WALK, "--compare", HOP, "--compare", HOP, "-o", "x.png", "--size", "64x64"]
    one_error_line(run_cli(*args), 2, kinds)
    assert list(tmp_path.iterdir()) == []
    assert run_cli("convert", WALK, "-o", "plain", "--frames", "1:5").exit_code == 0  # no suffix: BVH
    assert (tmp_path / "plain").read_text().startswith("HIERARCHY")


def test_i24_messages_have_no_none_location_and_cut_long_lists(tmp_path):
    from dataclasses import replace

    from mocapshape.errors import MocapshapeError
    from mocapshape.operations.closing import close

    clip = short_clip(tmp_path, frames=20)
    bad, big, twice = tmp_path / "bad.json", tmp_path / "big.json", tmp_path / "twice.json"
    bad.write_text('{"Hips": 3}')
    big.write_text(json.dumps({f"Missing{k}": f"New{k}" for k in range(400)}))
    twice.write_text('{"Hips": "A", "Hips": "B"}')
    line = one_error_line(run_cli("convert", clip, "--map", bad, "-o", tmp_path / "o.bvh"), 65, f"{bad}: joint")
    assert "None" not in line
    line = one_error_line(run_cli("convert", clip, "--map", big, "-o", tmp_path / "o.bvh"), 65, "and 395 more")
    assert len(line) < 300 and f"{big}: names 400 joints" in line
    one_error_line(
        run_cli("convert", clip, "--map", twice, "-o", tmp_path / "o.bvh"), 65, "names 'Hips' more than once"
    )
    bad.write_text('{"Hips": -1}')
    one_error_line(run_cli("distance", clip, clip, "--joint-weights", bad), 65, f"{bad}: weight of 'Hips'")
    anonymous = replace(read_bvh(clip).frames(0, 2), source=None)
    with pytest.raises(MocapshapeError) as caught:
        close(anonymous)
    assert str(caught.value).startswith("closing a loop needs at least 3 frames")
    assert not (tmp_path / "o.bvh").exists()


@pytest.mark.parametrize(
    "name, problem",
    [
        ("a\nb", "whitespace"),
        ("a b", "whitespace"),
        ("{", "braces"),
        ("x}", "braces"),
        ("a\x01", "control characters"),
        ("a\u200b", "control characters"),
        ("", "non-empty"),
    ],
    ids=["newline", "space", "open brace", "close brace", "control", "zero width", "empty"],
)
def test_i24_mapped_names_that_would_not_read_back_are_refused(tmp_path, name, problem):
    clip = short_clip(tmp_path, frames=10)
    mapping = tmp_path / "map.json"
    mapping.write_text(json.dumps({"Hips": name}))
    one_error_line(run_cli("convert", clip, "--map", mapping, "-o", tmp_path / "o.bvh"), 65, f"{mapping}", problem)
    assert not (tmp_path / "o.bvh").exists()


def test_i24_names_are_checked_in_the_library_and_the_writer(tmp_path):
    from dataclasses import replace

    from mocapshape.errors import ArgumentError, MotionDataError
    from mocapshape.io.bvh import write_bvh
    from mocapshape.model.editing import renamed

    motion = read_bvh(short_clip(tmp_path, frames=5))
    with pytest.raises(ArgumentError, match="whitespace"):
        renamed(motion, {"Hips": "a\tb"})
    for names in (("Hips\n",) + motion.skeleton.joint_names[1:], ("Chest",) * motion.skeleton.joint_count):
        odd = replace(motion, skeleton=replace(motion.skeleton, joint_names=names))
        with pytest.raises(MotionDataError, match="joint name"):
            write_bvh(odd, tmp_path / "o.bvh")
    assert not (tmp_path / "o.bvh").exists()


def test_i24_duplicate_joint_names_are_exit_65_with_both_lines_in_every_command(tmp_path):
    twice = tmp_path / "twice.bvh"
    twice.write_text(short_clip(tmp_path, frames=20).read_text().replace("JOINT LeftKnee", "JOINT RightKnee"))
    clip = tmp_path / "clip.bvh"
    for args in (
        ["info", twice],
        ["convert", twice, "-o", tmp_path / "o.bvh"],
        ["close", twice, "-o", tmp_path / "o.bvh"],
        ["blend", twice, clip, "-o", tmp_path / "o.bvh"],
        ["render", twice, "-o", tmp_path / "o.png"],
        ["contacts", twice],
        ["distance", clip, twice],
        ["align", clip, twice, "-o", tmp_path / "o.bvh"],
        ["concat", clip, twice, "-o", tmp_path / "o.bvh"],
    ):
        one_error_line(run_cli(*args), 65, f"{twice}:43: joint name 'RightKnee' is used twice (lines 14 and 43)")
    assert not list(tmp_path.glob("o.*"))


@pytest.fixture
def two_logs(tmp_path):
    """A three-motion batch logged at the default settings and at another --analysis-rate."""
    clips = [short_clip(tmp_path, "a.bvh", frames=24), short_clip(tmp_path, "b.bvh", 30, HOP), short_clip(tmp_path)]
    args = ["distance", *clips, "-j", "1", "-q"]
    logs = {}
    for name, extra in (("whole", []), ("other", ["--analysis-rate", "30"])):
        result = run_cli(*args, *extra, "--jsonl", tmp_path / f"{name}.jsonl", "-o", tmp_path / f"{name}.json")
        assert result.exit_code == 0, result.stderr
        logs[name] = (tmp_path / f"{name}.jsonl").read_bytes().split(b"\n")
    return args, logs, tmp_path


def test_i24_resume_refuses_rows_of_another_run_and_second_rows(two_logs):
    args, logs, tmp_path = two_logs
    whole, other = logs["whole"], logs["other"]
    rows = [json.loads(line) for line in whole[1:] if line]
    assert all(row["key"] == json.loads(whole[0])["key"] and "angle_degrees" in row for row in rows)
    assert any(abs(row["angle_degrees"]) > 1 for row in rows)  # degrees, as the report: not radians
    log = tmp_path / "mixed.jsonl"
    again = json.dumps({**json.loads(whole[1]), "distance": 9.0}).encode()
    for lines, problem in (
        ([*whole[:3], other[3]], "a row of another run"),  # the same pair, computed at another analysis rate
        ([*whole[:3], again], "a second row for pair (0, 1) (the first is line 2)"),
    ):
        log.write_bytes(b"\n".join(lines) + b"\n")
        one_error_line(run_cli(*args, "--jsonl", log, "--resume", "-o", tmp_path / "r.json"), 65, f"{log}:4:", problem)
        assert not (tmp_path / "r.json").exists()


def test_i24_resume_gives_the_uninterrupted_report_byte_for_byte(two_logs):
    args, logs, tmp_path = two_logs
    log = tmp_path / "part.jsonl"
    log.write_bytes(b"\n".join([logs["whole"][0], logs["whole"][2]]) + b"\n")  # one pair of three kept
    result = run_cli(*args, "--jsonl", log, "--resume", "-o", tmp_path / "resumed.json")
    assert result.exit_code == 0, result.stderr
    assert (tmp_path / "resumed.json").read_bytes() == (tmp_path / "whole.json").read_bytes()
    clip = tmp_path / "clip.bvh"  # an input edited in place: the log is of other contents
    clip.write_text(clip.read_text().replace("Frame Time: .0083333", "Frame Time: .01"))
    one_error_line(run_cli(*args, "--jsonl", log, "--resume"), 65, "the inputs' contents differ")


def test_i24_logged_degrees_give_back_the_printed_degrees():
    from mocapshape.batch.pairlog import radians_of

    angles = np.random.default_rng(24).uniform(-np.pi, np.pi, 5000)
    degrees = np.degrees(angles)
    assert all(float(np.degrees(radians_of(float(d)))) == d for d in degrees)


def test_i24_render_compare_takes_each_panels_own_skeleton(tmp_path):
    other = FIXTURES / "pybvh_test1_mixed_orders.bvh"  # 24 joints against CMU's 31, another up axis and unit
    for args in ([WALK, "--compare", other], [other, "--compare", WALK]):
        result = run_cli("render", *args, "--frames", "1:20", "--size", "256x128", "-o", tmp_path / "x.png", "--force")
        assert result.exit_code == 0, result.stderr
    from mocapshape.pictures.camera import fit_cameras

    walk, odd = read_bvh(WALK)[1:20], read_bvh(other)[1:20]
    assert walk.up_axis() != odd.up_axis()
    for camera, motion in zip(fit_cameras([walk, odd], (256, 128)), (walk, odd)):
        assert abs(camera.up[motion.up_axis()]) > 0.8  # each panel's own up axis is up on screen


@pytest.mark.parametrize("value", ["1e-320", "5e-324"])
def test_i24_a_cutoff_that_derives_an_infinite_kernel_is_exit_2(tmp_path, value):
    clip = short_clip(tmp_path, frames=20)
    one_error_line(run_cli("distance", clip, clip, "--cutoff", value), 2, "infinitely long filter kernel")
    one_error_line(run_cli("align", clip, clip, "--cutoff", value, "-o", tmp_path / "o.bvh"), 2, "cutoff")
    assert not (tmp_path / "o.bvh").exists()


def test_i24_close_on_a_static_zero_offset_file_with_directions_is_exit_65(tmp_path):
    zero = tmp_path / "zero.bvh"
    zero.write_text(TINY_BVH.replace("OFFSET 0 10 0", "OFFSET 0 0 0").replace("OFFSET 0 5 0", "OFFSET 0 0 0"))
    result = run_cli("close", zero, "-o", tmp_path / "z.bvh", "--geometry", "directions")
    one_error_line(result, 65, f"{zero}: nothing to close with geometry 'directions'")
    assert not (tmp_path / "z.bvh").exists()


def test_i24_close_that_cannot_reach_its_tolerance_stops_when_it_stalls(tmp_path):
    clip = short_clip(tmp_path, frames=40)
    out, report = tmp_path / "loop.bvh", tmp_path / "loop.json"
    started = time.perf_counter()
    result = run_cli("close", clip, "--whole", "--tolerance", "1e-300", "-o", out, "--report", report)
    assert time.perf_counter() - started < 60
    one_error_line(result, 1, "closing stalled above the tolerance 1e-300 rad", "the output was written")
    written = json.loads(report.read_text())
    assert written["stalled"] and not written["converged"] and written["iterations"] < 200
    assert written["max_rotation_error_after"] < 1e-9 and read_bvh(out).frame_count == 39


@pytest.mark.parametrize(
    "args",
    [
        ["close", "CLIP", "--max-iterations", "\u0661\u0662"],
        ["close", "CLIP", "--max-iterations", "1_0"],
        ["close", "CLIP", "--tolerance", "1_0"],
        ["close", "CLIP", "--tolerance", "\uff10.\uff11"],
        ["distance", "CLIP", "CLIP", "-j", "\uff12"],
        ["distance", "CLIP", "CLIP", "--frames", "\u0661:"],
        ["render", "CLIP", "--size", "\uff1640x480"],
        ["blend", "CLIP", "CLIP", "--transition", "1_0:1"],
    ],
    ids=["arabic int", "underscore int", "underscore float", "fullwidth float", "jobs", "range", "size", "window"],
)
def test_i24_numbers_are_ascii_only(tmp_path, args):
    clip = short_clip(tmp_path, frames=20)
    args = [clip if a == "CLIP" else a for a in args] + ["-o", tmp_path / "o.bvh"] * (args[0] != "distance")
    one_error_line(run_cli(*args), 2, "Invalid value")
    assert not (tmp_path / "o.bvh").exists()


def star(joints: int) -> str:
    """BVH text of a root with ``joints - 1`` children (each with an End Site) and two frames."""
    lines = ["HIERARCHY", "ROOT J0", "{", "OFFSET 0 0 0", "CHANNELS 6 Xposition Yposition Zposition Zrotation "
             "Xrotation Yrotation"]  # fmt: skip
    for k in range(1, joints):
        lines += [f"JOINT J{k}", "{", "OFFSET 0 1 0", "CHANNELS 3 Zrotation Xrotation Yrotation"]
        lines += ["End Site", "{", "OFFSET 0 1 0", "}", "}"]
    channels = 6 + 3 * (joints - 1)
    lines += [
        "}",
        "MOTION",
        "Frames: 2",
        "Frame Time: 0.0333333",
        " ".join(["0"] * channels),
        " ".join(["1"] * channels),
    ]
    return "\n".join(lines) + "\n"


def test_i24_memory_is_estimated_before_large_allocations(tmp_path, monkeypatch):
    wide = tmp_path / "wide.bvh"
    wide.write_text(star(5000))
    out = tmp_path / "o.bvh"
    monkeypatch.setenv("MOCAPSHAPE_MAX_MEMORY", "8G")
    line = one_error_line(run_cli("convert", wide, "--fps", "1e6", "-o", out), 2, "33,334 frames", "79.5 GiB")
    assert "budget of 8 GiB (an option asked for it" in line
    clip, hop = short_clip(tmp_path, frames=40), short_clip(tmp_path, "hop.bvh", frames=40, source=HOP)
    cases = [
        (["blend", clip, hop, "--frame-count", "100000", "-o", out, "--max-memory", "50M"], 2, "the blend of 31"),
        (["render", clip, "-o", tmp_path / "r.gif", "--size", "8000x8000", "--max-memory", "100M"], 2, "pictures"),
        (["distance", clip, hop, "--max-memory", "100K"], 65, "the input makes it that large"),
        (["convert", clip, "-o", out, "--max-memory", "1_0"], 2, "is not a size"),
    ]
    for args, code, part in cases:
        one_error_line(run_cli(*args), code, part)
    monkeypatch.setenv("MOCAPSHAPE_MAX_MEMORY", "lots")
    one_error_line(run_cli("convert", clip, "-o", out), 2, "MOCAPSHAPE_MAX_MEMORY: 'lots' is not a size")
    assert not out.exists() and not (tmp_path / "r.gif").exists()


def test_i24_running_out_of_memory_anyway_is_one_line_not_a_traceback(tmp_path):
    """Under an address-space limit, with the budget set above it, numpy's MemoryError is one line and exit 1."""
    resource = pytest.importorskip("resource")
    wide = tmp_path / "wide.bvh"
    wide.write_text(star(5000))

    def limited():
        resource.setrlimit(resource.RLIMIT_AS, (2 << 30, resource.getrlimit(resource.RLIMIT_AS)[1]))

    completed = mocapshape_process(
        "convert", wide, "--fps", "1e6", "-o", tmp_path / "o.bvh", "--max-memory", "1T", preexec_fn=limited
    )
    assert completed.returncode == 1, completed.stderr
    assert completed.stderr.startswith("Error: out of memory") and completed.stderr.count("\n") == 1
    assert not (tmp_path / "o.bvh").exists()


def test_i24_a_batch_written_with_o_ends_with_a_summary_line(tmp_path):
    clips = [short_clip(tmp_path, f"walk_{k}.bvh", frames=20 + 4 * k) for k in range(2)]
    clips += [short_clip(tmp_path, f"hop_{k}.bvh", frames=20 + 4 * k, source=HOP) for k in range(2)]
    args = ["distance", *clips, "--label-pattern", "^([a-z]+)_", "-j", "1", "-q"]
    result = run_cli(*args, "-o", tmp_path / "r.json")
    assert result.exit_code == 0, result.stderr
    summary = result.stderr.splitlines()[-1]
    assert summary.startswith(f"wrote {tmp_path / 'r.json'}: 6 pairs of 4 motions in ")
    assert (
        "leave-one-out 1-NN" in summary and "% elastic" in summary and "% unaligned over 4 labelled motions" in summary
    )
    assert "wrote" not in run_cli(*args, "--json").stderr  # data on stdout: no summary line among it


def test_i24_make_test_prints_the_reason_of_every_skip():
    recipe = (ROOT / "Makefile").read_text().split("\ntest: ", 1)[1].split("\n\n", 1)[0]
    assert "pytest" in recipe and " -rs" in recipe


def test_i24_start_up_loads_only_what_the_command_needs():
    """--help loads neither numpy nor rich; info (reading a file) loads neither numba, scipy nor matplotlib. The
    times are in bench/bench_startup.py."""
    code = (
        "import sys\n"
        "from click.testing import CliRunner\n"
        "from mocapshape.cli import cli\n"
        "heavy = ('numba', 'scipy', 'matplotlib', 'numpy', 'rich')\n"
        "assert CliRunner().invoke(cli, ['--help']).exit_code == 0\n"
        "print(' '.join(m for m in heavy if m in sys.modules))\n"
        f"assert CliRunner().invoke(cli, ['info', {str(WALK)!r}]).exit_code == 0\n"
        "print(' '.join(m for m in heavy if m in sys.modules))\n"
    )
    completed = subprocess.run([PYTHON, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert completed.returncode == 0, completed.stderr
    assert completed.stdout.split("\n")[:2] == ["", "numpy rich"]


def test_i24_mp4_without_ffmpeg_is_a_usage_error(tmp_path, monkeypatch):
    import mocapshape.pictures.render as render

    monkeypatch.setattr(render, "ffmpeg_available", lambda: False)
    one_error_line(run_cli("render", WALK, "-o", tmp_path / "x.mp4"), 2, "writing MP4 needs ffmpeg")
    assert not (tmp_path / "x.mp4").exists()

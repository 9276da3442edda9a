"""Benchmark BVH read/write: mocapshape vs bvhio vs a naive pure-Python reader/writer.

Measures, for (a) ../shared/bvh/lafan_bvhtools/test.bvh (7184 frames, 22 joints; skipped if absent) and
(b) a generated, seeded 10,000-frame x 31-joint file (96 channels, ZYX like CMU, 4-6 decimals, ~9 MB):
  read time  - best of 3, seconds (wall clock, perf_counter)
  write time - best of 3, seconds, writing the motion just read to a temp file (where the tool can write)
  peak MB    - tracemalloc peak during one extra read (Python + numpy allocations; the result is kept alive)
  peak/file  - that peak divided by the file size
Every measurement runs in a fresh subprocess with a timeout (bvhio loops forever if Frames: exceeds the rows).
Then checks the targets on file (b) and mocapshape's write -> read bit-identical round trip.

Run from the repo root:  .venv/bin/python bench/bench_parse.py
"""

import json
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

LAFAN = Path(__file__).resolve().parents[1].parent / "shared/bvh/lafan_bvhtools/test.bvh"
TIMEOUT = 4 * 120  # seconds per worker subprocess (4 calls of at most ~120 s)
TOOLS = {"mocapshape": "mocapshape", "bvhio": "bvhio flat read", "naive": "naive Python"}


def naive_read(path):
    """Pure-Python reader: count channels from CHANNELS lines, float() every MOTION value in loops."""
    lines = Path(path).read_text().splitlines()
    header = next(n for n, line in enumerate(lines) if line.strip().lower().startswith("frame time")) + 1
    channels = sum(int(line.split()[1]) for line in lines[:header] if line.strip().startswith("CHANNELS"))
    rows = [[float(word) for word in line.split()] for line in lines[header:] if line.strip()]
    assert all(len(row) == channels for row in rows), "frame row with the wrong number of values"
    return "\n".join(lines[:header]) + "\n", rows


def naive_write(data, path):
    header, rows = data
    with open(path, "w") as out:
        out.write(header + "".join(" ".join([repr(v) for v in row]) + "\n" for row in rows))


def operations(tool):
    """(read(path) -> data, write(data, path)) for a tool."""
    if tool == "mocapshape":
        from mocapshape.io.bvh import read_bvh, write_bvh

        return (lambda p: read_bvh(p, warnings=[])), (lambda m, p: write_bvh(m, p))
    if tool == "bvhio":
        import bvhio  # readAsBvh: the flat BvhContainer (per-joint Pose keyframes), no Joint hierarchy

        return bvhio.readAsBvh, (lambda c, p: bvhio.writeBvh(p, c))
    return naive_read, naive_write


def worker(tool, op, path):
    """Runs in the subprocess: times 3 calls of op, then (for reads) one tracemalloc'd read; prints JSON."""
    read, write = operations(tool)
    data, times, peak = read(path) if op == "write" else None, [], None
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(3):
            start = time.perf_counter()
            read(path) if op == "read" else write(data, Path(tmp) / "out.bvh")
            times.append(time.perf_counter() - start)
    if op == "read":
        tracemalloc.start()
        result = read(path)  # noqa: F841 (kept alive until the peak is taken)
        peak = tracemalloc.get_traced_memory()[1]
    print(json.dumps({"time": min(times), "peak": peak}))


def measure(tool, op, path):
    """Result dict from a worker subprocess, or {'error': text}."""
    try:
        done = subprocess.run(
            [sys.executable, __file__, "--worker", tool, op, str(path)], capture_output=True, text=True, timeout=TIMEOUT
        )
    except subprocess.TimeoutExpired:
        return {"error": f"timed out after {TIMEOUT} s"}
    if done.returncode:
        return {"error": (done.stderr.strip().splitlines() or ["failed"])[-1][:70]}
    return json.loads(done.stdout.strip().splitlines()[-1])


def generate(path, frames=10_000, seed=0):
    """Deterministic 31-joint BVH: root (6 ch) + 5 chains of 6 joints (3 ch, ZYX), each chain ends in an End Site."""
    rng = np.random.default_rng(seed)
    out = [
        "HIERARCHY",
        "ROOT Hips",
        "{",
        "\tOFFSET 0.000000 0.000000 0.000000",
        "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation",
    ]
    for chain in ("LeftLeg", "RightLeg", "Spine", "LeftArm", "RightArm"):
        for k in range(6):
            t, off = "\t" * (k + 1), " ".join(f"{v:.6f}" for v in rng.uniform(-20, 20, 3))
            out += [
                f"{t}JOINT {chain}{k}",
                t + "{",
                f"{t}\tOFFSET {off}",
                f"{t}\tCHANNELS 3 Zrotation Yrotation Xrotation",
            ]
        t = "\t" * 7
        out += [t + "End Site", t + "{", t + "\tOFFSET 0.000000 5.000000 0.000000", t + "}"]
        out += ["\t" * depth + "}" for depth in range(6, 0, -1)]
    out += ["}", "MOTION", f"Frames: {frames}", "Frame Time: 0.008333"]
    time_axis = np.arange(frames)[:, None] / 120.0
    amp, freq, phase = rng.uniform(10, 120, 96), rng.uniform(0.2, 2.0, 96), rng.uniform(0, 6.3, 96)
    values = amp * np.sin(2 * np.pi * freq * time_axis + phase) + rng.normal(0, 0.5, (frames, 96))
    values[:, :3] = np.cumsum(rng.normal(0, 0.3, (frames, 3)), axis=0) + [0, 90, 0]  # root translation (cm)
    row = " ".join(f"%.{d}f" for d in rng.integers(4, 7, 96)) + "\n"
    Path(path).write_text("\n".join(out) + "\n" + (row * frames) % tuple(values.ravel().tolist()))


def cells(read, write, size):
    """'read s, write s, peak MB, peak/file' for one tool and file; '-' = not measured, ERR = failed (see below)."""
    show = lambda r, value, spec: "ERR" if "error" in r else "-" if value is None else f"{value:{spec}}"
    peak = read.get("peak")
    return (
        f"{show(read, read.get('time'), '.3f'):>8} {show(write, write.get('time'), '.3f'):>8} "
        f"{show(read, peak and peak / 1e6, '.1f'):>8} {show(read, peak and peak / size, '.1f'):>6}"
    )


def main():
    tmp = tempfile.TemporaryDirectory()
    generated = Path(tmp.name) / "gen_10000x31.bvh"
    generate(generated)
    inputs = {"(a) lafan test.bvh": LAFAN, "(b) generated 10000x31": generated}
    if not LAFAN.exists():
        print(f"skipped (a): {LAFAN} not found")
        del inputs["(a) lafan test.bvh"]
    tools = list(TOOLS)
    if subprocess.run([sys.executable, "-c", "import bvhio"], capture_output=True).returncode:
        print("bvhio cannot be imported (pip install bvhio); its row is left out")
        tools.remove("bvhio")
    results = {
        (t, op, name): measure(t, op, path) for name, path in inputs.items() for t in tools for op in ("read", "write")
    }
    print("\n" + " " * 18 + "".join(f"| {n} ({p.stat().st_size / 1e6:.2f} MB)".ljust(35) for n, p in inputs.items()))
    print(f"{'reader':<18}" + f"| {'read s':>8} {'write s':>8} {'peak MB':>8} {'x file':>6} " * len(inputs))
    for t in tools:
        print(
            f"{TOOLS[t]:<18}"
            + "".join(
                f"| {cells(results[t, 'read', n], results[t, 'write', n], p.stat().st_size)} "
                for n, p in inputs.items()
            )
        )
    for (t, op, name), r in results.items():
        if "error" in r:
            print(f"  ERR {TOOLS[t]} {op} {name}: {r['error']}")
    print("(bvhio write = bvhio.writeBvh of the readAsBvh container; naive write = ' '.join(repr(v)) per row)")

    name, size = "(b) generated 10000x31", generated.stat().st_size
    get = lambda tool, op, key: results.get((tool, op, name), {}).get(key) or np.nan
    print(f"\nTargets on (b), {size / 1e6:.2f} MB:")
    read_s, write_s = get("mocapshape", "read", "time"), get("mocapshape", "write", "time")
    speedup, ratio = get("bvhio", "read", "time") / read_s, get("mocapshape", "read", "peak") / size
    for passed, text in [
        (read_s <= 0.25, f"mocapshape read <= 0.25 s: {read_s:.3f} s"),
        (speedup >= 5, f"mocapshape read >= 5x faster than bvhio flat read: {speedup:.1f}x"),
        (write_s <= 0.6, f"mocapshape write <= 0.6 s: {write_s:.3f} s"),
        (ratio <= 5, f"mocapshape read peak <= 5x file size: {ratio:.2f}x"),
    ]:
        print(f"  {'PASS' if passed else 'FAIL'}  {text}")  # a missing number is nan, and fails
    from mocapshape.io.bvh import read_bvh, write_bvh

    first = read_bvh(generated, warnings=[])
    write_bvh(first, Path(tmp.name) / "roundtrip.bvh")
    again = read_bvh(Path(tmp.name) / "roundtrip.bvh", warnings=[])
    same = first.channel_values.shape == again.channel_values.shape and np.array_equal(
        first.channel_values.view(np.uint64), again.channel_values.view(np.uint64)
    )
    print(
        f"  {'PASS' if same else 'FAIL'}  mocapshape write -> read round trip bit-identical "
        f"({first.frame_count} frames x {first.channel_values.shape[1]} channels)"
    )
    tmp.cleanup()


if __name__ == "__main__":
    if sys.argv[1:2] == ["--worker"]:
        worker(*sys.argv[2:5])
    else:
        main()

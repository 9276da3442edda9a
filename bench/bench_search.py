"""Elastic search in long takes: recovery of distorted windows, speed and memory on a 10-minute take, and
dtaidistance's subsequence DTW side by side (issue 18, "Long takes").

Run (from the repository root):

    PYTHONPATH=. python bench/bench_search.py [--windows 105] [--seed 1] [--held-out] [--speed] [--dtai]
        [--cycles] [--shared ../shared/bvh]

- **Recovery** (default): windows of 1 to 4 s cut at random places of the long takes (LaFAN1 test.bvh, CMU 01_01
  and 12_01, the Bandai-1 and the Xia clips each joined by concat; ``search_cases.py``), each retimed by a smooth
  warp (up to +-20 % speed), resampled to another frame rate and turned about the up axis, searched for in their
  take (``mocapshape.search``, k = 5, defaults). Prints recall@1 and recall@5 (the match starts within 0.1 s of
  the cut), the pruned share and the time per query. ``--held-out`` draws from other takes (the 100 Bandai-2
  clips joined, SFU jogging and cartwheel, the boxing take) with another seed.
- **Speed** (``--speed``): a 10-minute 120 fps take (LaFAN1 test.bvh resampled to 120 fps, its mirror image, and
  the take played backwards), a 4 s distorted query from it; the time to prepare the take (once per take and
  metric, cacheable), the search proper on one core (best of 3), and the peak memory of the search (tracemalloc:
  numpy arrays) beside the process's peak resident size.
- **dtaidistance** (``--dtai``, where it is importable): ``SubsequenceAlignment.kbest_matches_fast`` (subsequence
  DTW in C, k = 5, overlap 0, the same window bounds) on the same features (each motion's analysis-curve SRV
  nodes, per second of its own time, the arrays the elastic DP reads), on the recovery set and the speed take:
  its time and recall beside ours.
- **Cycles** (``--cycles``): gait cycles of every walk and run of ../shared/bvh, their count and durations; and
  the largest distance (frames at 30 fps) from a reference footstrike of tests/data/contacts to a cycle boundary.
"""

import argparse
import resource
import sys
import time
import tracemalloc
from dataclasses import replace
from pathlib import Path

import numpy as np

import mocapshape
from mocapshape.model import editing
from mocapshape.operations.concat import concatenate
from mocapshape.operations.prepared import configuration_for, prepare
from mocapshape.operations.windows import prepared_span
from mocapshape.takes import engine

sys.path.insert(0, str(Path(__file__).resolve().parent))
from search_cases import SHARED, Case, distorted, read, takes, windows
from timing import best_of

TOLERANCE = 0.1  # seconds: a match starting this near the cut is a hit


def held_out(shared: Path) -> dict:
    """Takes the recovery set does not use: Bandai-2 clips joined, SFU jogging and cartwheel, the boxing take."""
    from search_cases import _steady

    clips = [read(shared, str(p.relative_to(shared))) for p in sorted((shared / "bandai2_classes").glob("*.bvh"))]
    return {
        "bandai2": concatenate(_steady(clips)),
        "sfu_jog": read(shared, "sfu_beeveeh/0005_Jogging001.bvh"),
        "sfu_cartwheel": read(shared, "sfu_beeveeh/0007_Cartwheel001.bvh"),
        "boxing": read(shared, "boxing_assimp/Boxing_Toes.bvh"),
    }


def recovery(found: dict, cases: list[Case], k: int = 5) -> dict:
    """Search each case in its take; hits at rank 1 and within the top k, the pruned share, the time per query."""
    hits1 = hits5 = 0
    pruned, seconds, misses = [], 0.0, []
    for name, take in found.items():
        group = [case for case in cases if case.take == name]
        if not group:
            continue
        start = time.perf_counter()
        matches = mocapshape.search([case.query for case in group], [take], k=k)
        seconds += time.perf_counter() - start
        pruned.append(matches.pruned)
        origin = take.first_frame * take.frame_time
        for index, case in enumerate(group):
            ours = [m for m in matches if m.query_index == index]
            errors = [abs(m.start_seconds - origin - case.start) for m in ours]
            hits1 += bool(errors) and errors[0] <= TOLERANCE
            hits5 += any(e <= TOLERANCE for e in errors)
            if not (errors and errors[0] <= TOLERANCE):
                misses.append((name, round(case.start, 2), round(case.seconds, 2), [round(e, 2) for e in errors]))
    count = len(cases)
    return {
        "windows": count,
        "recall@1": hits1 / count,
        "recall@5": hits5 / count,
        "pruned": float(np.mean(pruned)) if pruned else 0.0,
        "seconds per query": seconds / count,
        "misses": misses,
    }


def features(motion, configuration) -> np.ndarray:
    """The analysis-curve SRV nodes of a motion per second of its own time (so a query and a take compare)."""
    prepared = prepare(motion, configuration=configuration)
    return prepared.q / np.sqrt(prepared_span(prepared))


def dtai_search(query: np.ndarray, series: np.ndarray, k: int, shortest: int, longest: int):
    """dtaidistance's k best subsequence matches (C), as (start, stop) node ranges."""
    from dtaidistance.subsequence.dtw import subsequence_alignment

    alignment = subsequence_alignment(query, series, use_c=True)
    found = alignment.kbest_matches_fast(k=k, overlap=0, minlength=shortest, maxlength=longest)
    return [tuple(match.segment) for match in found]


def dtai_recovery(found: dict, cases: list[Case], k: int = 5) -> dict:
    hits1 = hits5 = 0
    seconds = 0.0
    for name, take in found.items():
        group = [case for case in cases if case.take == name]
        if not group:
            continue
        configuration = configuration_for(group[0].query)
        series = features(take, configuration)
        node = prepared_span(prepare(take, configuration=configuration)) / (len(series) - 1)
        for case in group:
            query = features(case.query, configuration)
            span = (len(query) - 1) * node
            start = time.perf_counter()
            segments = dtai_search(query, series, k, int(0.5 * span / node), int(2 * span / node))
            seconds += time.perf_counter() - start
            errors = [abs(a * node - case.start) for a, _ in segments]
            hits1 += bool(errors) and errors[0] <= TOLERANCE
            hits5 += any(e <= TOLERANCE for e in errors)
    count = len(cases)
    return {
        "windows": count,
        "recall@1": hits1 / count,
        "recall@5": hits5 / count,
        "seconds per query": seconds / count,
    }


def ten_minute_take(shared: Path):
    """LaFAN1 test.bvh at 120 fps, its mirror image and the take played backwards: 10 minutes at 120 fps, and no
    stretch of it twice."""
    lafan = editing.resample(read(shared, "lafan_bvhtools/test.bvh"), 120.0)
    backwards = replace(lafan, channel_values=np.ascontiguousarray(lafan.channel_values[::-1]))
    take = concatenate([lafan, editing.mirror(lafan), backwards])
    return take[: 600 * 120 + 1]


def speed(shared: Path, dtai: bool) -> dict:
    take = ten_minute_take(shared)
    rng = np.random.default_rng(4)
    start = float(rng.uniform(10, take.duration - 10))
    query = distorted(take, start, 4.0, rng)
    configuration = configuration_for(query)
    began = time.perf_counter()
    prepared = prepare(take, configuration=configuration)
    preparation = time.perf_counter() - began
    wanted = prepare(query, configuration=configuration)
    seconds = prepared_span(wanted)
    work = [engine._Query(wanted.q, wanted.anchors, seconds, query.source)]
    plan = engine._plan(seconds, 5, None, None, engine.OVERLAP, True)
    engine.search_take(work, [plan], prepared, 0)  # compile and warm up
    tracemalloc.start()
    best, results, _ = best_of(3, engine.search_take, work, [plan], prepared, 0)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    matches, profile = results[0]
    report = {
        "take": f"{take.duration / 60:.1f} min at {take.fps:g} fps ({take.frame_count} frames, "
        f"{len(prepared.q)} nodes)",
        "query": f"{query.duration:.2f} s at {query.fps:g} fps, cut at {start:.2f} s",
        "prepare take (s)": preparation,
        "search (s, best of 3)": best,
        "top-1 start error (s)": abs(matches[0].start_seconds - start),
        "candidates / solved": f"{profile.candidates} / {profile.refined}",
        "search peak memory (MB, tracemalloc)": peak / 2**20,
        "process peak RSS (MB)": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "full table would be (MB)": len(wanted.q) * len(prepared.q) * 10 / 2**20,
    }
    if dtai:
        series = prepared.q / np.sqrt(prepared_span(prepared))
        features_query = wanted.q / np.sqrt(seconds)
        node = prepared_span(prepared) / (len(series) - 1)
        span = (len(features_query) - 1) * node
        tracemalloc.start()
        began = time.perf_counter()
        segments = dtai_search(features_query, series, 5, int(0.5 * span / node), int(2 * span / node))
        report["dtaidistance kbest_matches (s)"] = time.perf_counter() - began
        report["dtaidistance peak memory (MB, tracemalloc)"] = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
        report["dtaidistance top-1 start error (s)"] = abs(segments[0][0] * node - start) if segments else None
    return report


def cycles_report(shared: Path) -> dict:
    """Gait cycles of the walks and runs of ../shared/bvh: per file, how many and their mean duration."""
    names = sorted(
        p for p in shared.glob("*/*.bvh") if any(w in p.name for w in ("walk", "run", "Jog", "_01_", "_13_"))
    )
    rows = {}
    for path in names:
        motion = mocapshape.read(path, warnings=[])
        motion = motion[1:] if "cmu_" in str(path) else motion
        found = mocapshape.cycles(motion)
        durations = [(c.stop - c.start) * motion.frame_time for c in found.cycles]
        rows[str(path.relative_to(shared))] = (found.method, len(found), float(np.mean(durations)) if durations else 0)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--windows", type=int, default=105)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--held-out", action="store_true")
    parser.add_argument("--speed", action="store_true")
    parser.add_argument("--dtai", action="store_true")
    parser.add_argument("--cycles", action="store_true")
    parser.add_argument("--shared", type=Path, default=SHARED)
    arguments = parser.parse_args()
    if arguments.cycles:
        for name, (method, count, mean) in cycles_report(arguments.shared).items():
            print(f"{name:55s} {method:16s} {count:3d} cycles, mean {mean:.2f} s")
    if arguments.speed:
        for key, value in speed(arguments.shared, arguments.dtai).items():
            print(f"{key:45s} {value:.3f}" if isinstance(value, float) else f"{key:45s} {value}")
    if arguments.speed or arguments.cycles:
        return
    found = held_out(arguments.shared) if arguments.held_out else takes(arguments.shared)
    cases = windows(found, arguments.windows, arguments.seed)
    print(f"takes: {', '.join(f'{n} ({t.duration:.0f} s)' for n, t in found.items())}; {len(cases)} windows")
    ours = recovery(found, cases)
    print(
        f"mocapshape.search: recall@1 {ours['recall@1']:.3f}, recall@5 {ours['recall@5']:.3f}, "
        f"{ours['seconds per query']:.2f} s per query (take preparation included), pruned {ours['pruned']:.0%}"
    )
    for miss in ours["misses"]:
        print("  miss:", miss)
    if arguments.dtai:
        theirs = dtai_recovery(found, cases)
        print(
            f"dtaidistance kbest_matches: recall@1 {theirs['recall@1']:.3f}, recall@5 {theirs['recall@5']:.3f}, "
            f"{theirs['seconds per query']:.2f} s per query (search only)"
        )


if __name__ == "__main__":
    main()

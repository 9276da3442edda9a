"""Library scale: the exact 1-NN graph of 1,000 clips read straight from an archive, by lower bounds, against
brute force on a subset.

Run: PYTHONPATH=. .venv/bin/python bench/bench_scale.py [ARCHIVE] [--subset N] [--no-full] [-j JOBS]
     (from the repository root; default ARCHIVE ../shared/corpus/bandai2_1000.tar.xz, N 200, JOBS 2)

Data: ../shared/corpus/bandai2_1000.tar.xz (1,000 Bandai-Namco-2 clips, 100 per class, CC BY-NC 4.0: read in
place, never copied), labels from the names (``dataset-2_<class>_``). What is timed, under the default metric:

1. reading and preparing every clip straight from the archive (``collect_inputs`` expands it to
   ``archive::member`` names; one pass over the compressed tar; SRVs in ``jobs`` processes);
2. unless --no-full: the exact 1-NN graph of all the clips (``neighbours_from``, the search behind
   ``mocapshape.nearest`` and ``distance LIB --nearest 1``) on ``jobs`` workers: wall time, CPU time, pairs computed
   and their share, leave-one-out 1-NN accuracy over the 10 classes;
3. a subset of N clips (every (1000 / N)-th, so all classes): brute force (every pair, as ``distance_matrix``
   computes them) and the search by bounds, with their times, and whether the neighbours and distances are
   identical; the brute-force time of the whole set is extrapolated from the subset's time per pair;
4. an index of all the clips but the first (``mocapshape index``'s file, built from the prepared SRVs), written and
   loaded, and the first clip queried against it (top 5: reading, preparing and the search);
5. peak memory (resident set) of this process and of the largest worker.

The machine's 2 cores are shared with other work, so times are noisy; the load average is printed with them, and
CPU seconds beside wall seconds.
"""

import argparse
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

from mocapshape.batch import collect_inputs
from mocapshape.batch.backends import Workload, run_pairs
from mocapshape.batch.classification import nearest_lists, nearest_neighbour_summary
from mocapshape.batch.nearest import neighbours_from
from mocapshape.batch.preparation import _sources, prepare_all
from mocapshape.model.metric import Metric

REPOSITORY = Path(__file__).resolve().parents[1]
ARCHIVE = REPOSITORY.parent / "shared" / "corpus" / "bandai2_1000.tar.xz"
PATTERN = "dataset-2_([^_]+)_"


def cpu() -> float:
    times = os.times()
    return times.user + times.system + times.children_user + times.children_system


def load() -> str:
    return "load " + " ".join(f"{value:.1f}" for value in os.getloadavg())


def say(text: str) -> None:
    print(text, flush=True)


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("archive", nargs="?", default=str(ARCHIVE))
    parser.add_argument("--subset", type=int, default=200)
    parser.add_argument("--no-full", action="store_true")
    parser.add_argument("-j", "--jobs", type=int, default=2)
    arguments = parser.parse_args()
    if not Path(arguments.archive).is_file():
        say(f"{arguments.archive}: not found; nothing to measure")
        return 0
    jobs, metric = arguments.jobs, Metric()

    start, spent = time.perf_counter(), cpu()
    entries = collect_inputs([arguments.archive], label_pattern=PATTERN)
    prepared, kept, _, configuration, reference = prepare_all(_sources(entries, None), metric, jobs=jobs)
    names, labels = [s.name for s in kept], [s.label for s in kept]
    say(
        f"read and prepared {len(prepared)} clips from {Path(arguments.archive).name}: "
        f"{time.perf_counter() - start:.1f} s wall, {cpu() - spent:.1f} s CPU ({load()})"
    )

    def work_of(indices):
        chosen = [prepared[k] for k in indices]
        return Workload(
            [p.q for p in chosen], [p.anchors for p in chosen], configuration.diagonal, configuration.heading, metric
        )

    everything = list(range(len(prepared)))
    if not arguments.no_full:
        start, spent = time.perf_counter(), cpu()
        found = neighbours_from(
            work_of(everything), configuration, names, labels, [p.frames for p in prepared], 1, jobs=jobs
        )
        wall = time.perf_counter() - start
        accuracy = found.classification["accuracy"] if found.classification else float("nan")
        say(
            f"exact 1-NN graph of {len(names)} clips, -j {jobs}: {wall:.1f} s wall ({wall / 60:.1f} min), "
            f"{cpu() - spent:.1f} s CPU; {found.computed:,} of {found.total:,} pairs computed "
            f"({100 * found.fraction:.2f}%); mean bound / distance over them {found.bound_ratio:.3f}; "
            f"leave-one-out 1-NN accuracy {100 * accuracy:.1f}% over {len(set(labels))} classes ({load()})"
        )
        per_class = found.classification["per_class"] if found.classification else {}
        say("  per class: " + ", ".join(f"{c} {100 * a:.0f}%" for c, a in per_class.items()))

    step = max(1, len(prepared) // arguments.subset)
    subset = everything[::step][: arguments.subset]
    sub_names, sub_labels = [names[k] for k in subset], [labels[k] for k in subset]
    work = work_of(subset)
    pairs = [(i, j) for i in range(len(subset)) for j in range(i + 1, len(subset))]
    matrix = np.zeros((len(subset), len(subset)))

    def collect(rows):
        for i, j, d, *_ in rows:
            matrix[i, j] = matrix[j, i] = d

    start, spent = time.perf_counter(), cpu()
    run_pairs(work, pairs, jobs=jobs, on_result=collect)
    brute_wall, brute_cpu = time.perf_counter() - start, cpu() - spent
    say(
        f"brute force on {len(subset)} clips: {len(pairs):,} pairs in {brute_wall:.1f} s wall, {brute_cpu:.1f} s CPU "
        f"({1000 * brute_cpu / len(pairs):.2f} ms CPU a pair; {load()})"
    )
    start, spent = time.perf_counter(), cpu()
    found = neighbours_from(
        work, configuration, sub_names, sub_labels, [prepared[k].frames for k in subset], 1, jobs=jobs
    )
    bounded_wall, bounded_cpu = time.perf_counter() - start, cpu() - spent
    brute = nearest_lists(sub_names, matrix, 1)
    same = found.indices == [[sub_names.index(n["file"]) for n in b["neighbours"]] for b in brute] and (
        found.distances == [[n["distance"] for n in b["neighbours"]] for b in brute]
    )
    brute_accuracy = nearest_neighbour_summary(matrix, sub_labels)["accuracy"]
    say(
        f"by bounds on the same {len(subset)}: {found.computed:,} of {found.total:,} pairs "
        f"({100 * found.fraction:.2f}%) in {bounded_wall:.1f} s wall, {bounded_cpu:.1f} s CPU; "
        f"neighbours and distances identical to brute force: {same}; 1-NN accuracy {100 * brute_accuracy:.1f}% "
        f"(brute) / {100 * found.classification['accuracy']:.1f}% (bounds)"
    )
    total = len(prepared) * (len(prepared) - 1) // 2
    say(
        f"brute force of all {len(prepared)} clips, extrapolated from the subset's CPU per pair: "
        f"{total * brute_cpu / len(pairs) / jobs / 60:.1f} min on {jobs} cores"
    )

    query_bench(prepared, kept, configuration, reference, names)

    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    say(f"peak memory: {own:.0f} MB this process, {children:.0f} MB the largest worker")
    return 0 if same else 1


def query_bench(prepared, kept, configuration, reference, names) -> None:
    """An index of all the clips but the first (from the prepared SRVs), written, loaded, and the first clip (as a
    BVH file) queried against it, top 5: the query's time covers reading, preparing and the search."""
    import tempfile

    from mocapshape.batch.index import index_from, load_index, query_index, write_index
    from mocapshape.io.bvh import read_input

    with tempfile.TemporaryDirectory() as folder:
        path, clip = Path(folder) / "library.msi", Path(folder) / "query.bvh"
        clip.write_bytes(read_input(names[0]))
        start = time.perf_counter()
        write_index(index_from(prepared[1:], kept[1:], configuration, reference), path)
        written = time.perf_counter() - start
        start = time.perf_counter()
        library = load_index(str(path))
        loaded = time.perf_counter() - start
        start = time.perf_counter()
        result = query_index(library, [str(clip)], 5, jobs=1)
        say(
            f"index of {len(library.names)} clips: written in {written:.1f} s, {path.stat().st_size / 1e6:.0f} MB, "
            f"loaded in {loaded:.2f} s; one held-out clip queried, top 5, in {time.perf_counter() - start:.2f} s "
            f"({result.computed} of {result.total} pairs computed; nearest "
            f"{Path(library.names[result.indices[0][0]]).name} at {result.distances[0][0]:.3f}; {load()})"
        )


if __name__ == "__main__":
    sys.exit(main())

"""The elastic (Karcher) mean of motion sets: energy per iteration, speed, nearest class mean, fdasrsf, feet.

Run: PYTHONPATH=. .venv/bin/python bench/bench_mean.py [energy] [speed] [classes] [fdasrsf] [feet] [bands]
(from the repository root; no argument runs every part). Data: ../shared/bvh (a set that is absent is reported
and left out). The machine's 2 cores are shared, so times are noisy; the load average is printed with them.

  energy   mocapshape.mean(clips) of every Bandai-Namco-1 class (4 contents x 6 styles), every Bandai-Namco-2 class
           (10 x 10), the Xia walks (4) and the CMU-skeleton walks (the Xia walks, CMU 12_01 and 131_01, the last
           read through the 3ds Max joint names): per set the energy (sum of squared distances to the mean) at each
           iterate, whether it ever rose, the iterations, the stopping rule and the seconds.
  speed    the mean of 10 Bandai-Namco-2 clips (the walk class) from files, reading and preparing included, with
           jobs=1 and jobs=2: seconds, iterations and seconds per iteration (the medoid's pairs counted apart).
  classes  nearest class mean on Bandai-Namco-2, leave-one-out: each clip is assigned to the class whose mean is
           nearest (the mean of its own class taken without it), beside leave-one-out 1-NN on the same distances.
           The pairwise matrix is computed once (it gives the 1-NN and every class mean's medoid); the 110 means
           and the 1,000 clip-to-mean distances run in 2 worker processes.
  fdasrsf  the root path of each Bandai-Namco-2 walk (the carrier's analysis curve, body heights, turned so that
           its travel points along +x, resampled to 100 points and scaled to unit length): our Karcher mean
           (fixed heading: fdasrsf's rotation is off) against fdasrsf's ``fdacurve(beta, mode="O", N=100,
           scale=False).karcher_mean(rotation=False)``; the elastic distance between the two means' unit SRVs
           relative to their norm (1), both energies on our DP, and both times.
  bands    each walk take (CMU 12_01, the Bandai-Namco-1 walks, three Xia walks) cut into its gait cycles and
           averaged: the mean standard deviation over 0-100 % of the cycle of hip, knee and ankle angles, read at the
           elastic warps against plain time normalization.
  feet     the mean walk of each Bandai-Namco-1 and Bandai-Namco-2 walk class and of the CMU 12_01 gait cycles:
           its foot quality (measure_feet: contact time, sliding share, deepest penetration) beside its inputs'.
"""

import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

REPOSITORY = Path(__file__).resolve().parents[1]
SHARED = REPOSITORY.parent / "shared" / "bvh"
sys.path.insert(0, str(REPOSITORY))

import mocapshape  # noqa: E402
from mocapshape.batch import collect_inputs  # noqa: E402
from mocapshape.batch.backends import worker_pool  # noqa: E402
from mocapshape.model.metric import Metric  # noqa: E402
from mocapshape.operations.comparison import compare_srvs  # noqa: E402
from mocapshape.statistics.karcher import centred, karcher_mean  # noqa: E402
from mocapshape.statistics.mean import medoid, prepare_set  # noqa: E402
from mocapshape.statistics.registration import Registrar  # noqa: E402


def cpu_seconds() -> float:
    """User and system CPU time of this process and its finished children (worker pools), seconds."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def load() -> str:
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def sets() -> dict[str, list]:
    """Named lists of motions (or paths) for the energy part; sets whose files are absent are left out."""
    found: dict[str, list] = {}
    bandai1, bandai2, xia = SHARED / "bandai1", SHARED / "bandai2_classes", SHARED / "xia_dme"
    for content in ("walk", "run", "bow", "bye"):
        files = sorted(bandai1.glob(f"dataset-1_{content}_*.bvh"))
        if files:
            found[f"bandai1 {content}"] = files
    for entry in sorted({p.name.split("_")[1] for p in bandai2.glob("dataset-2_*.bvh")}):
        found[f"bandai2 {entry}"] = sorted(bandai2.glob(f"dataset-2_{entry}_*.bvh"))
    walks = [xia / n for n in ("neutral_01_000.bvh", "sexy_01_000.bvh", "sexy_01_001.bvh", "strutting_01_000.bvh")]
    if all(p.is_file() for p in walks):
        found["xia walks"] = walks
        cmu = [SHARED / "cmu_pybvh" / "cmu_12_01_walk.bvh", SHARED / "cmu131_bvh11" / "131_01.bvh"]
        if all(p.is_file() for p in cmu):
            first = mocapshape.read(walks[0])
            found["cmu walks"] = (
                [first]
                + [mocapshape.read(p) for p in walks[1:]]
                + [
                    mocapshape.read(cmu[0])[1:],
                    mocapshape.read(cmu[1])[120:600],  # the walk between its start and its stop
                ]
            )
    return found


def energy_part() -> None:
    print(f"\n## Energy per iterate ({load()})")
    print("set | n | energy at each iterate | rose | most halvings | iterations | stopped by | s | s per iteration")
    for name, items in sets().items():
        joint_map = "auto" if name == "cmu walks" else None
        started = time.perf_counter()
        result = mocapshape.mean(items, joint_map=joint_map, footplants=False)
        seconds = time.perf_counter() - started
        energies = [h["energy"] for h in result.history]
        rose = any(b > a for a, b in zip(energies, energies[1:]))
        shown = " -> ".join(f"{e:.4g}" for e in energies)
        per = seconds / max(result.iterations, 1)
        halved = max(h["halvings"] for h in result.history)
        centring = 100 * (result.energy / energies[-1] - 1)
        print(f"{name} | {len(items)} | {shown} (centred {result.energy:.4g}, {centring:+.1f}%) | {rose} | {halved} | "
              f"{result.iterations} | {result.reason} | {seconds:.2f} | {per:.2f}")  # fmt: skip


def speed_part() -> None:
    files = sorted((SHARED / "bandai2_classes").glob("dataset-2_walk_*.bvh"))[:10]
    if len(files) < 10:
        print("\n## Speed: bandai2_classes absent")
        return
    print(f"\n## Speed: the mean of {len(files)} Bandai-Namco-2 walks from files ({load()})")
    mocapshape.mean(files[:2], footplants=False)  # compile and load the kernels once
    for jobs in (1, 2):
        started, cpu = time.perf_counter(), cpu_seconds()
        result = mocapshape.mean(files, jobs=jobs)
        seconds, cpu = time.perf_counter() - started, cpu_seconds() - cpu
        n = len(files)
        per = (result.settings["seconds"]) / max(result.iterations, 1)
        print(
            f"jobs={jobs}: {seconds:.2f} s in all (limit 10 s: {'PASS' if seconds <= 10 else 'FAIL'}), "
            f"CPU {cpu:.2f} s; "
            f"{result.iterations} iterations, {per:.2f} s per iteration (medoid's {n * (n - 1) // 2} pairs "
            f"included in the mean's {result.settings['seconds']:.2f} s), {result.settings['comparisons']} comparisons"
        )


_DATA: dict = {}


def _init(data: dict) -> None:
    from mocapshape.batch.backends import single_threaded

    single_threaded()
    _DATA.update(data)


def _class_mean(members: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """The (centred) mean SRV and anchors of the clips ``members``, started at their medoid."""
    qs, anchors, configuration, distances = _DATA["qs"], _DATA["anchors"], _DATA["configuration"], _DATA["d"]
    start = members[medoid(distances[np.ix_(members, members)])]
    with Registrar([qs[k] for k in members], [anchors[k] for k in members], configuration.diagonal,
                   configuration.heading, configuration.metric) as work:  # fmt: skip
        state = centred(work, karcher_mean(work, qs[start], anchors[start]))
    return state.q, state.anchors


def _to_mean(q_mean: np.ndarray, anchors: np.ndarray, k: int) -> float:
    configuration = _DATA["configuration"]
    return compare_srvs(
        q_mean,
        _DATA["qs"][k],
        configuration.diagonal,
        configuration.metric,
        heading=configuration.heading,
        anchors=(anchors, _DATA["anchors"][k]),
    ).distance


def _left_out(task: tuple[int, list[int]]) -> tuple[int, float]:
    """Clip k's distance to the mean of its class without it."""
    k, members = task
    return k, _to_mean(*_class_mean([m for m in members if m != k]), k)


def _full(task: tuple[str, list[int]]) -> tuple[str, list[float]]:
    """A class's mean over all its clips, and every clip's distance to it."""
    label, members = task
    q_mean, anchors = _class_mean(members)
    return label, [_to_mean(q_mean, anchors, k) for k in range(len(_DATA["qs"]))]


def classes_part() -> None:
    folder = SHARED / "bandai2_classes"
    entries = collect_inputs([str(folder)], label_pattern="dataset-2_([^_]+)_")
    if not entries:
        print("\n## Nearest class mean: bandai2_classes absent")
        return
    print(f"\n## Nearest class mean, Bandai-Namco-2 leave-one-out ({len(entries)} clips; {load()})")
    started = time.perf_counter()
    _, prepared = prepare_set([e.path for e in entries], Metric())
    configuration = prepared[0].configuration
    labels = [e.label for e in entries]
    qs, anchors = [p.q for p in prepared], [p.anchors for p in prepared]
    distances = Registrar(
        qs, anchors, configuration.diagonal, configuration.heading, configuration.metric, jobs=2
    ).pairwise()
    matrix_seconds = time.perf_counter() - started
    masked = distances + np.diag(np.full(len(qs), np.inf))
    nearest = [labels[int(np.argmin(row))] for row in masked]
    one_nn = np.mean([a == b for a, b in zip(nearest, labels)])
    names = sorted(set(labels))
    members = {c: [k for k, label in enumerate(labels) if label == c] for c in names}
    data = {"qs": qs, "anchors": anchors, "configuration": configuration, "d": distances}
    started = time.perf_counter()
    to_class = np.zeros((len(qs), len(names)))
    with worker_pool(2, _init, data) as pool:
        for label, row in pool.map(_full, [(c, members[c]) for c in names]):
            to_class[:, names.index(label)] = row
        tasks = [(k, members[labels[k]]) for k in range(len(qs))]
        for k, d in pool.map(_left_out, tasks, chunksize=4):
            to_class[k, names.index(labels[k])] = d
    means_seconds = time.perf_counter() - started
    assigned = [names[int(np.argmin(row))] for row in to_class]
    accuracy = np.mean([a == b for a, b in zip(assigned, labels)])
    print(f"nearest class mean: {100 * accuracy:.1f}% (target 85%: {'PASS' if accuracy >= 0.85 else 'FAIL'}); "
          f"1-NN on the same distances: {100 * one_nn:.1f}%")  # fmt: skip
    print(f"pairwise matrix {matrix_seconds:.1f} s; 110 means and 1,000 distances to them {means_seconds:.1f} s")
    for c in names:
        wrong = [(Path(entries[k].path).stem, assigned[k]) for k in members[c] if assigned[k] != c]
        print(f"  {c}: {len(members[c]) - len(wrong)}/{len(members[c])}" + (f"; wrong: {wrong}" if wrong else ""))


def root_paths(files: list[Path], points: int) -> list[np.ndarray]:
    """Each motion's root path (analysis curve, body heights) turned so its travel points along +x (about the up
    axis), resampled to ``points`` points by parameter and scaled to unit length; arrays (points, 3)."""
    _, prepared = prepare_set(files, Metric())
    up = prepared[0].configuration.up
    h1, h2 = (up + 1) % 3, (up + 2) % 3
    paths = []
    for p in prepared:
        path = p.curve.points[0][:, 0]
        travel = path[-1] - path[0]
        angle = np.arctan2(travel[h2], travel[h1])
        c, s = np.cos(-angle), np.sin(-angle)
        turned = path.copy()
        turned[:, h1], turned[:, h2] = c * path[:, h1] - s * path[:, h2], s * path[:, h1] + c * path[:, h2]
        t = np.linspace(0.0, 1.0, len(turned))
        resampled = np.stack([np.interp(np.linspace(0.0, 1.0, points), t, turned[:, a]) for a in range(3)], axis=1)
        length = np.sum(np.linalg.norm(np.diff(resampled, axis=0), axis=1))
        paths.append((resampled - resampled[0]) / length)
    return paths


UNCAPPED_ITERATIONS, UNCAPPED_TOLERANCE = 200, 1e-8


def uncapped_fdasrsf_mean(model, start: np.ndarray | None = None):
    """fdasrsf's own ``fdacurve.karcher_mean`` (rotation off, not in parallel) with its hard-coded caps raised:
    ``maxit = 20`` to UNCAPPED_ITERATIONS and the energy-change tolerance ``told = 5e-3`` to UNCAPPED_TOLERANCE (its
    step ``delta = 0.5`` and the rest as they are), to tell its early stop from a different minimum; started from
    the SRV ``start`` (3, points) instead of its first curve's, if given."""
    import contextlib
    import inspect
    import io
    import textwrap

    method = type(model).karcher_mean
    source = textwrap.dedent(inspect.getsource(method))
    edited = source.replace("maxit = 20", f"maxit = {UNCAPPED_ITERATIONS}").replace(
        "told = 5 * 1e-3", f"told = {UNCAPPED_TOLERANCE!r}"
    )
    if start is not None:
        edited = edited.replace("mu = self.q[:, :, 0]", "mu = START.copy()")
    if edited.count(str(UNCAPPED_ITERATIONS)) != 1 or repr(UNCAPPED_TOLERANCE) not in edited:
        raise RuntimeError("fdasrsf's karcher_mean changed: its caps were not found")
    if start is not None and "START" not in edited:
        raise RuntimeError("fdasrsf's karcher_mean changed: its start was not found")
    namespace = {**vars(sys.modules[method.__module__]), "START": start}
    exec(compile(edited, "<fdasrsf karcher_mean, caps raised>", "exec"), namespace)
    with contextlib.redirect_stdout(io.StringIO()):
        namespace["karcher_mean"](model, rotation=False, parallel=False)
    return model


def fdasrsf_part() -> None:
    try:
        from fdasrsf import fdacurve
    except ImportError:
        print("\n## fdasrsf: not installed (pip install 'mocapshape[bench]')")
        return
    files = sorted((SHARED / "bandai2_classes").glob("dataset-2_walk_*.bvh"))
    if not files:
        print("\n## fdasrsf: bandai2_classes absent")
        return
    from mocapshape.elastic import elastic_distance
    from mocapshape.geometry.heading import Heading
    from mocapshape.geometry.manifold import Curve, Euclidean, ProductSpace
    from mocapshape.geometry.srv import srv_nodes, srv_nodes_inverse
    from mocapshape.statistics.projection import norm

    points = 100
    paths = root_paths(files, points)
    space, diagonal = ProductSpace((Euclidean(1),), ("root",)), np.ones(3)
    qs = [srv_nodes(Curve((p[:, None],)), space, diagonal) for p in paths]
    metric = Metric(heading="fixed", coarse_to_fine=False)
    heading = Heading(np.zeros(1, bool), 1)
    print(f"\n## Against fdasrsf: Karcher means of {len(paths)} root paths in R^3 ({points} points; {load()})")
    started = time.perf_counter()
    registrar = Registrar(qs, [np.zeros((0, 3))] * len(qs), diagonal, heading, metric)
    distances = registrar.pairwise()
    with registrar as work:
        start = medoid(distances)
        state = centred(work, karcher_mean(work, qs[start], np.zeros((0, 3)), tolerance=1e-4))
    ours_seconds = time.perf_counter() - started
    beta = np.stack([p.T for p in paths], axis=2)  # (3, points, curves)
    started = time.perf_counter()
    model = fdacurve(beta, mode="O", N=points, scale=False)
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):
        model.karcher_mean(rotation=False, parallel=False)
    theirs_seconds = time.perf_counter() - started
    uncapped = uncapped_fdasrsf_mean(fdacurve(beta, mode="O", N=points, scale=False))
    import fdasrsf.curve_functions as cf
    from scipy.interpolate import CubicSpline

    ours_curve = srv_nodes_inverse(state.q, Curve((np.zeros((1, 1, 3)),)), space, diagonal).points[0][:, 0]
    theirs_curve = model.beta_mean.T

    def unit_srv(curve: np.ndarray, samples: int) -> np.ndarray:  # cubic through the points, then the node SRV
        fine = CubicSpline(np.linspace(0.0, 1.0, len(curve)), curve, axis=0)(np.linspace(0.0, 1.0, samples))
        q = srv_nodes(Curve((fine[:, None],)), space, diagonal)
        return q / norm(q, diagonal)

    def gap(a: np.ndarray, b: np.ndarray, samples: int) -> float:
        return elastic_distance(unit_srv(a, samples), unit_srv(b, samples), diagonal, coarse_to_fine=False).distance

    arc_length = cf.resamplecurve(ours_curve.T.copy(), points).T  # our mean, reparametrized: a gap of 0 in theory
    for samples in (points, 1000):
        between, floor = gap(ours_curve, theirs_curve, samples), gap(ours_curve, arc_length, samples)
        print(f"elastic distance between the two means' unit SRVs ({samples} samples, cubic): {100 * between:.2f}% "
              f"of their norm (target 2%: {'PASS' if between <= 0.02 else 'FAIL'}); the DP's floor there (our "
              f"mean against its own arc-length resampling) {100 * floor:.2f}%")  # fmt: skip
    uncapped_curve, uncapped_iterations = uncapped.beta_mean.T, len(uncapped.qun) - 1

    for samples in (points, 1000):
        between = gap(ours_curve, uncapped_curve, samples)
        print(f"... against fdasrsf's own iteration with its caps raised (maxit {UNCAPPED_ITERATIONS}, told "
              f"{UNCAPPED_TOLERANCE:g}; it ran {uncapped_iterations} iterations) ({samples} samples): "
              f"{100 * between:.2f}% (target 2%: {'PASS' if between <= 0.02 else 'FAIL'})")  # fmt: skip
    ours_q = cf.curve_to_q(cf.resamplecurve(ours_curve.T.copy(), points), scale=True)[0]
    restarted = uncapped_fdasrsf_mean(fdacurve(beta, mode="O", N=points, scale=False), start=ours_q)
    print(f"fdasrsf's iteration (caps raised) started at our mean: {len(restarted.qun) - 1} iterations, ends "
          f"{100 * gap(ours_curve, restarted.beta_mean.T, 1000):.2f}% from it (1000 samples; the floor "
          f"{100 * gap(ours_curve, arc_length, 1000):.2f}%)")  # fmt: skip
    units = [q / norm(q, diagonal) for q in qs]

    def energy(curve: np.ndarray) -> float:
        q = unit_srv(curve, points)
        return float(sum(elastic_distance(q, u, diagonal, coarse_to_fine=False).distance ** 2 for u in units))

    def their_energy(curve: np.ndarray) -> float:
        return float(
            sum(
                cf.elastic_distance_curve(curve.T.copy(), model.beta[:, :, i].copy(), rotation=False)[0] ** 2
                for i in range(len(paths))
            )
        )

    print(f"energy on our DP: ours {energy(ours_curve):.5f}, fdasrsf's {energy(theirs_curve):.5f}; on fdasrsf's "
          f"elastic_distance_curve (rotation off): ours {their_energy(ours_curve):.5f}, fdasrsf's "
          f"{their_energy(theirs_curve):.5f}, fdasrsf's started at ours "
          f"{their_energy(restarted.beta_mean.T):.5f}")  # fmt: skip
    print(f"time: ours {ours_seconds:.2f} s ({state.iterations} iterations, the medoid's pairs included), "
          f"fdasrsf {theirs_seconds:.2f} s ({len(model.qun) - 1} iterations)")  # fmt: skip


def feet_part() -> None:
    from mocapshape.feet.footskate import measure_feet
    from mocapshape.statistics.cycles import gait_cycles, striking_side

    print(f"\n## Feet of mean walks ({load()})")
    groups = {
        "bandai1 walks": sorted((SHARED / "bandai1").glob("dataset-1_walk_*.bvh")),
        "bandai2 walks": sorted((SHARED / "bandai2_classes").glob("dataset-2_walk_*.bvh")),
    }
    take = mocapshape.read(REPOSITORY / "data" / "fixtures" / "cmu_12_01_walk.bvh")[1:]
    groups["cmu 12_01 cycles"] = gait_cycles(take, side=striking_side(take))
    for name, items in groups.items():
        if not items:
            continue
        result = mocapshape.mean(items)
        mean_feet = measure_feet(result.motion)
        inputs = [measure_feet(m) for m in result.inputs]
        contact, sliding = np.mean([f.contact_time for f in inputs]), np.mean([f.sliding for f in inputs])
        print(
            f"{name}: mean contact {mean_feet.contact_time:.2f}, sliding {mean_feet.sliding:.2f}, deepest "
            f"{mean_feet.penetration_max:.4f} body heights; inputs contact {contact:.2f}, sliding {sliding:.2f}, "
            f"deepest {max(f.penetration_max for f in inputs):.4f}"
        )


def bands_part() -> None:
    from mocapshape.statistics.cycles import gait_bands, gait_cycles, striking_side

    print(f"\n## Gait bands: mean SD (degrees) over the cycles of each walk take, elastic / plain ({load()})")
    takes = sorted((SHARED / "bandai1").glob("dataset-1_walk_*.bvh")) + [
        SHARED / "xia_dme" / n for n in ("neutral_01_000.bvh", "sexy_01_000.bvh", "strutting_01_000.bvh")
    ]
    takes = [REPOSITORY / "data" / "fixtures" / "cmu_12_01_walk.bvh"] + [t for t in takes if t.is_file()]
    narrower = total = 0
    for path in takes:
        take = mocapshape.read(path)[1:] if path.name.startswith("cmu") else mocapshape.read(path)
        side = striking_side(take)
        try:
            cycles = gait_cycles(take, side=side)
        except ValueError as error:
            print(f"{path.name}: {error}")
            continue
        if len(cycles) < 2:
            print(f"{path.name}: one cycle")
            continue
        bands = gait_bands(mocapshape.mean(cycles, footplants=False), side=side)["mean_sd_degrees"]
        cells = ", ".join(f"{name} {v['elastic']:.2f} / {v['plain']:.2f}" for name, v in bands.items())
        narrower += sum(v["elastic"] < v["plain"] for v in bands.values())
        total += len(bands)
        print(f"{path.name} ({len(cycles)} cycles, {side}): {cells}")
    print(f"elastic band narrower than plain in {narrower} of {total} (take, angle) cases")


PARTS = {
    "energy": energy_part,
    "speed": speed_part,
    "classes": classes_part,
    "fdasrsf": fdasrsf_part,
    "feet": feet_part,
    "bands": bands_part,
}

if __name__ == "__main__":
    for part in sys.argv[1:] or list(PARTS):
        PARTS[part]()

"""Distance reports over many motions: inputs, work done once per file, parallel pairs, resumable runs, 1-NN.

A run: collect inputs (files, folders searched for ``*.bvh``, glob patterns, list files with optional labels) ->
prepare each file once (read, SRV; optionally from an on-disk cache keyed by file content and settings) -> compute
the pairs in chunks on a backend (in-process, local worker processes, or a Dask cluster) -> stream each finished
pair to a JSON Lines log (so a long run leaves usable partial results and can be resumed) -> assemble the report.

Only distances are kept per pair, never warps: a run of N files holds its N SRVs and three N x N float64 matrices.
The report depends only on the inputs and settings, not on the backend or worker count (pairs are computed by the
same deterministic code and placed by index).

Public names: Entry, collect_inputs, prepare_all, run_pairs, distance_report, nearest_neighbour_summary,
nearest_lists, report_csv, BatchInputError.
"""

import glob
import hashlib
import json
import os
import re
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import elastic
from .analysis import REPORT_VERSION, Settings, motion_curve, per_joint
from .bvh import read_bvh
from .elastic import ElasticResult, Warp, elastic_distance, warp_cost
from .errors import InputNotFoundError, MocapshapeError, MotionDataError, OutputError, SkeletonMismatchError



class BatchInputError(MotionDataError):
    """Some inputs of a batch cannot be used; ``problems`` lists (path, message) for each."""

    def __init__(self, problems, codes=()):
        self.problems = problems
        # every input missing: 66 (EX_NOINPUT) like a single missing file; otherwise bad data, 65
        self.exit_code = 66 if codes and all(code == 66 for code in codes) else 65
        lines = "; ".join(message for _, message in problems[:5])
        more = f" (and {len(problems) - 5} more)" if len(problems) > 5 else ""
        hint = "; fix them or pass --skip-bad" if len(problems) > 1 else ""
        super().__init__(f"{lines}{more}{hint}" if len(problems) == 1 else
                         f"{len(problems)} inputs cannot be used: {lines}{more}{hint}")


@dataclass(frozen=True)
class Entry:
    """One input of a batch: its path and optional class label."""

    path: str
    label: str | None = None


def collect_inputs(items, list_file=None, label_pattern=None) -> list[Entry]:
    """Expand files, folders (recursively, ``*.bvh``) and glob patterns, plus lines of ``list_file``
    (``path`` or ``path<TAB or ,>label``; relative paths are relative to the list file). Files keep the order given;
    folders and patterns expand sorted, and add a file they have already added only once.
    ``label_pattern`` is a regular expression searched in each file name; its first group (or group ``label``) is
    the label."""
    found = []  # (path, label); files named twice stay twice, folders and patterns add each file once
    expanded = set()
    for item in items:
        path = Path(item)
        if path.is_dir():
            matches = sorted(str(p) for p in path.rglob("*") if p.suffix.lower() == ".bvh" and p.is_file())
        elif path.exists() or not glob.has_magic(item):
            matches = [item]
        else:
            matches = sorted(glob.glob(item, recursive=True))
            if not matches:
                raise InputNotFoundError(f"{item}: no file matches this pattern")
        explicit = matches == [item]
        for match in matches:
            if explicit or match not in expanded:
                found.append((match, None))
                expanded.add(match)
    if list_file:
        position = {path: k for k, (path, _) in enumerate(found)}
        for path, label in _read_list(list_file).items():
            if path in position:
                found[position[path]] = (path, label)  # the list labels a file also named or expanded
            else:
                found.append((path, label))
    entries = [Entry(path, label) for path, label in found]
    if label_pattern:
        pattern = re.compile(label_pattern)
        entries = [Entry(e.path, e.label if e.label is not None else _label_from(pattern, e.path)) for e in entries]
    return entries


def _read_list(list_file) -> dict:
    base = Path(list_file).parent
    try:
        lines = Path(list_file).read_text().splitlines()
    except OSError:
        raise InputNotFoundError(f"{list_file}: cannot read the list file") from None
    result = {}
    for line in lines:
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        parts = re.split(r"\t|,", line.strip(), maxsplit=1)
        path = parts[0].strip()
        path = path if Path(path).is_absolute() else str(base / path)
        result[path] = parts[1].strip() if len(parts) > 1 and parts[1].strip() else None
    return result


def _label_from(pattern: re.Pattern, path: str) -> str | None:
    match = pattern.search(Path(path).name)
    if not match:
        return None
    return match.group("label") if "label" in pattern.groupindex else match.group(1 if pattern.groups else 0)


@dataclass(frozen=True, eq=False)
class Prepared:
    """What a pair needs of a file: its SRV (frames - 1, d); and for reporting its frame count."""

    path: str
    q: np.ndarray
    frames: int


def _cache_key(data: bytes, settings: Settings, frame_range, weights: np.ndarray) -> str:
    digest = hashlib.sha256(data)
    digest.update(json.dumps([repr(settings), frame_range, weights.tolist()]).encode())
    return digest.hexdigest()[:32]


def prepare_all(entries, settings: Settings, *, frame_range=None, cache_dir=None, skip_bad=False, strict=False,
                warnings=None):
    """Read and transform every file once. Returns (prepared, kept entries, coordinate weights, skeleton, skipped).

    Weights come from the first readable file's skeleton; a file whose skeleton differs, or that cannot be read, is
    a problem: all problems are collected first, then either raised together (before any pair work) or, with
    ``skip_bad``, reported as skipped.
    """
    motions, problems, codes = [], [], []
    for entry in entries:
        try:
            motion = read_bvh(entry.path, strict=strict, warnings=warnings if warnings is not None else [])
            motions.append((entry, motion.frames(*frame_range) if frame_range else motion))
        except MocapshapeError as error:
            problems.append((entry.path, str(error)))
            codes.append(error.exit_code)
    if not motions:
        raise BatchInputError(problems or [("", "no inputs")], codes)
    reference = motions[0][1]
    weights = motion_curve(reference, settings).coordinate_weights
    prepared, kept = [], []
    for entry, motion in motions:
        try:
            difference = reference.skeleton.first_difference(motion.skeleton)
            if difference:
                raise SkeletonMismatchError(f"{entry.path}: its skeleton differs from that of {reference.source} "
                                            f"(the first input): {difference}")
            prepared.append(_prepare_one(entry.path, motion, settings, reference.skeleton, frame_range, weights,
                                         cache_dir))
            kept.append(entry)
        except OutputError:
            raise  # the cache folder, not this input, is at fault
        except MocapshapeError as error:
            problems.append((entry.path, str(error)))
            codes.append(error.exit_code)
    if problems and not skip_bad:
        raise BatchInputError(problems, codes)
    skipped = [{"file": path, "error": message} for path, message in problems]
    return prepared, kept, weights, reference.skeleton, skipped


def _prepare_one(path, motion, settings, skeleton, frame_range, weights, cache_dir) -> Prepared:
    if cache_dir is None:
        return Prepared(path, motion_curve(motion, settings, skeleton=skeleton).q, motion.frame_count)
    key = _cache_key(Path(path).read_bytes(), settings, frame_range, weights)
    cached = Path(cache_dir) / f"{key}.npy"
    if cached.is_file():
        return Prepared(path, np.load(cached), motion.frame_count)
    q = motion_curve(motion, settings, skeleton=skeleton).q
    temporary = cached.with_suffix(f".{os.getpid()}.tmp.npy")
    try:
        Path(cache_dir).mkdir(parents=True, exist_ok=True)
        np.save(temporary, q)
        os.replace(temporary, cached)
    except OSError as error:
        raise OutputError(f"{cache_dir}: cannot write the cache ({error.strerror})") from None
    return Prepared(path, q, motion.frame_count)


def pair_values(q_a, q_b, weights, settings: Settings) -> tuple[float, float, float]:
    """(forward, backward, unaligned) distances of one pair; forward warps b onto a."""
    identity = warp_cost(q_a, q_b, weights, Warp.identity())
    unaligned = float(np.sqrt(max(identity.sum(), 0.0)))
    if not settings.align:
        return unaligned, unaligned, unaligned
    options = dict(max_step=settings.max_step, coarse_to_fine=settings.coarse_to_fine, band=settings.band,
                   identity_cost=identity)
    forward = elastic_distance(q_a, q_b, weights, **options).distance
    backward = elastic_distance(q_b, q_a, weights, **options).distance
    return forward, backward, unaligned


def _chunk_values(qs, weights, settings, pairs):
    return [(i, j) + pair_values(qs[i], qs[j], weights, settings) for i, j in pairs]


def _dask_chunk(qs, weights, settings, pairs):
    elastic.USE_BLAS = False  # one single-threaded task per worker process
    return _chunk_values(qs, weights, settings, pairs)


_WORKER = {}


def _worker_init(qs, weights, settings):
    # Workers are the parallelism: a multi-threaded BLAS in each of them would thrash the cores.
    elastic.USE_BLAS = False
    _WORKER.update(qs=qs, weights=weights, settings=settings)


def _worker_chunk(pairs):
    return _chunk_values(_WORKER["qs"], _WORKER["weights"], _WORKER["settings"], pairs)


def _chunks(pairs, workers):
    """Chunks of pairs, about 8 per worker and at most 256 pairs each, so scheduling overhead stays small."""
    size = max(1, min(256, len(pairs) // max(1, 8 * workers)))
    return [pairs[k:k + size] for k in range(0, len(pairs), size)]


def run_pairs(qs, weights, settings, pairs, *, jobs=1, scheduler=None, on_result=None):
    """Compute ``pairs`` [(i, j)] and call ``on_result(rows)`` with each finished chunk's rows
    ``(i, j, forward, backward, unaligned)``. ``scheduler``: None (local), ``"local"`` (an embedded Dask cluster of
    ``jobs`` workers) or the address of a Dask scheduler."""
    if not pairs:
        return
    if scheduler is not None:
        _run_dask(qs, weights, settings, pairs, jobs, scheduler, on_result)
    elif jobs <= 1 or len(pairs) <= 4:
        for chunk in _chunks(pairs, 1):
            on_result(_chunk_values(qs, weights, settings, chunk))
    else:
        with ProcessPoolExecutor(jobs, initializer=_worker_init, initargs=(qs, weights, settings)) as pool:
            for future in as_completed([pool.submit(_worker_chunk, c) for c in _chunks(pairs, jobs)]):
                on_result(future.result())


CONNECT_SECONDS = 10  # how long to try to reach a Dask scheduler


def _run_dask(qs, weights, settings, pairs, jobs, scheduler, on_result):
    try:
        from distributed import Client, LocalCluster, as_completed as dask_completed
    except ImportError:
        raise MocapshapeError("Dask is not installed: pip install 'mocapshape[dask]' (dask[distributed])") from None
    cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True, dashboard_address=None) \
        if scheduler == "local" else None
    try:
        with Client(cluster if cluster is not None else scheduler, timeout=CONNECT_SECONDS) as client:
            shared = client.scatter([qs, weights, settings], broadcast=True)
            workers = len(client.scheduler_info()["workers"]) or jobs
            futures = [client.submit(_dask_chunk, *shared, chunk, pure=False) for chunk in _chunks(pairs, workers)]
            for future in dask_completed(futures):
                on_result(future.result())
    except OSError as error:
        raise MocapshapeError(f"cannot reach the Dask scheduler {scheduler}: {error}") from None
    finally:
        if cluster is not None:
            cluster.close()


class PairLog:
    """The JSON Lines log of a run: a header naming the files and settings, then one line per finished pair."""

    def __init__(self, path, header: dict, resume: bool):
        self.path, self.header, self.done = Path(path), header, {}
        if resume:
            self.done = self._read()
        try:
            self.stream = open(self.path, "a" if resume else "w", encoding="utf-8")
        except OSError as error:
            raise OutputError(f"{self.path}: cannot write the pair log ({error.strerror})") from None
        if not resume:
            self._write(header)

    def _read(self) -> dict:
        try:
            lines = self.path.read_text(encoding="utf-8").split("\n")
        except OSError:
            raise InputNotFoundError(f"{self.path}: cannot resume, no such JSON Lines file") from None
        try:
            header = json.loads(lines[0])
        except json.JSONDecodeError:
            raise MotionDataError(f"{self.path}:1: not a mocapshape pair log") from None
        if header != self.header:
            raise MotionDataError(f"{self.path}: was written for other inputs or settings; cannot resume from it")
        done = {}
        for line in lines[1:]:
            try:
                row = json.loads(line)
                done[(row["i"], row["j"])] = (row["forward"], row["backward"], row["unaligned"])
            except (json.JSONDecodeError, KeyError, TypeError):
                continue  # a partial last line of an interrupted run
        if lines[-1].strip():
            with open(self.path, "a", encoding="utf-8") as stream:
                stream.write("\n")  # so appended rows start on a line of their own
        return done

    def _write(self, row: dict) -> None:
        self.stream.write(json.dumps(row) + "\n")
        self.stream.flush()

    def add(self, rows, files) -> None:
        for i, j, forward, backward, unaligned in rows:
            self._write({"i": i, "j": j, "a": files[i], "b": files[j], "forward": forward, "backward": backward,
                         "unaligned": unaligned})

    def close(self):
        self.stream.close()


def distance_report(entries, settings: Settings = Settings(), *, frame_range=None, reference=None, jobs=1,
                    scheduler=None, jsonl=None, resume=False, cache_dir=None, skip_bad=False, nearest=0,
                    strict=False, warnings=None, on_progress=None) -> dict:
    """The distance report of a batch (see the module docstring); ``reference`` (an Entry) compares one against
    all instead of all pairs. ``on_progress(done, total)`` is called as pairs finish."""
    entries = [e if isinstance(e, Entry) else Entry(str(e)) for e in entries]
    everything = ([reference] if reference else []) + entries
    prepared, kept, weights, skeleton, skipped = prepare_all(everything, settings, frame_range=frame_range,
                                                             cache_dir=cache_dir, skip_bad=skip_bad, strict=strict,
                                                             warnings=warnings)
    if reference and (not kept or kept[0] != reference):
        raise MotionDataError(f"{reference.path}: the reference cannot be used")
    files = [p.path for p in prepared]
    n = len(files)
    if n < 2:
        raise MotionDataError("distance needs at least two usable motions")
    pairs = [(0, k) for k in range(1, n)] if reference else [(i, j) for i in range(n) for j in range(i + 1, n)]
    header = {"type": "mocapshape pair log", "version": REPORT_VERSION, "files": files,
              "settings": repr(settings), "frame_range": list(frame_range) if frame_range else None,
              "reference": bool(reference)}
    log = PairLog(jsonl, header, resume) if jsonl else None
    results = dict(log.done) if log else {}
    todo = [pair for pair in pairs if pair not in results]
    total, finished = len(pairs), len(pairs) - len(todo)

    def collect(rows):
        nonlocal finished
        for i, j, *values in rows:
            results[(i, j)] = tuple(values)
        if log:
            log.add(rows, files)
        finished += len(rows)
        if on_progress:
            on_progress(finished, total)

    if on_progress:
        on_progress(finished, total)
    try:
        run_pairs([p.q for p in prepared], weights, settings, todo, jobs=jobs, scheduler=scheduler,
                  on_result=collect)
    finally:
        if log:
            log.close()
    report = _assemble(files, kept, prepared, results, settings, skeleton, reference, skipped)
    if n == 2 and not reference:
        report["pair"] = _pair_detail(prepared, weights, settings, skeleton)
    if nearest and not reference:
        report["nearest"] = nearest_lists(files, np.array(report["distance"]), nearest)
    return report


def _assemble(files, kept, prepared, results, settings, skeleton, reference, skipped) -> dict:
    n = len(files)
    forward, unaligned = np.zeros((n, n)), np.zeros((n, n))
    for (i, j), (f, b, u) in results.items():
        forward[i, j], forward[j, i] = f, b
        unaligned[i, j] = unaligned[j, i] = u
    distance = 0.5 * (forward + forward.T)
    report = {"version": REPORT_VERSION, "files": files, "frames": [p.frames for p in prepared],
              "settings": settings.describe(skeleton), "skipped": skipped}
    if reference:
        report["reference"] = files[0]
        report["files"] = files[1:]
        report["frames"] = report["frames"][1:]
        for name, matrix in (("distance", distance), ("forward", forward), ("unaligned", unaligned)):
            report[name] = matrix[0, 1:].tolist()
        report["backward"] = forward[1:, 0].tolist()
        return report
    report.update(distance=distance.tolist(), forward=forward.tolist(), unaligned=unaligned.tolist())
    labels = [e.label for e in kept]
    if any(label is not None for label in labels):
        report["labels"] = labels
        report["classification"] = {name: nearest_neighbour_summary(matrix, labels)
                                    for name, matrix in (("elastic", distance), ("unaligned", unaligned))}
    return report


def _pair_detail(prepared, weights, settings, skeleton) -> dict:
    """Each joint's share of the squared forward distance of a two-motion report (from the SRVs already made)."""
    options = dict(max_step=settings.max_step, coarse_to_fine=settings.coarse_to_fine, band=settings.band)
    if settings.align:
        forward = elastic_distance(prepared[0].q, prepared[1].q, weights, **options)
    else:
        identity = warp_cost(prepared[0].q, prepared[1].q, weights, Warp.identity())
        forward = ElasticResult(float(np.sqrt(max(identity.sum(), 0.0))), Warp.identity(), identity)
    return {"forward": forward.distance, "per_joint": per_joint(forward, skeleton)}


def nearest_neighbour_summary(matrix: np.ndarray, labels) -> dict:
    """Leave-one-out 1-nearest-neighbour classification: accuracy, per-class accuracy, confusion matrix.

    Files without a label are neither classified nor used as neighbours. Ties go to the lower index.
    """
    matrix = np.asarray(matrix, float)
    usable = np.array([label is not None for label in labels])
    index = np.flatnonzero(usable)
    names = [labels[k] for k in index]
    classes = sorted(set(names))
    block = matrix[np.ix_(index, index)].copy()
    np.fill_diagonal(block, np.inf)
    predicted = [names[k] for k in np.argmin(block, axis=1)]
    confusion = np.zeros((len(classes), len(classes)), int)
    for truth, guess in zip(names, predicted):
        confusion[classes.index(truth), classes.index(guess)] += 1
    per_class = {c: float(confusion[k, k] / confusion[k].sum()) for k, c in enumerate(classes)}
    return {"accuracy": float(np.mean([t == p for t, p in zip(names, predicted)])), "per_class": per_class,
            "classes": classes, "confusion": confusion.tolist(),
            "confusion_rows": "true class", "confusion_columns": "predicted class"}


def nearest_lists(files, matrix: np.ndarray, k: int) -> list[dict]:
    """For each file its ``k`` nearest other files by ``matrix``, nearest first (ties: lower index first)."""
    result = []
    for i, row in enumerate(matrix):
        order = [j for j in np.argsort(row, kind="stable") if j != i][:k]
        result.append({"file": files[i], "neighbours": [{"file": files[j], "distance": float(row[j])} for j in order]})
    return result


def report_csv(report: dict, key: str = "distance") -> str:
    """The ``key`` matrix of a distance report as CSV, with the file names as header and first column."""
    names = [str(f) for f in report["files"]]
    quote = lambda text: '"' + text.replace('"', '""') + '"' if any(c in text for c in ',"\n') else text
    lines = [",".join(["file"] + [quote(n) for n in names])]
    lines += [",".join([quote(name)] + [repr(float(v)) for v in row]) for name, row in zip(names, report[key])]
    return "\n".join(lines) + "\n"

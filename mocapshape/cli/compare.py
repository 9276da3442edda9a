"""Commands that compare motions: distance (a pair, a batch, against a reference) and align (the optimal time
warp, written as the retimed motion)."""

import time
from typing import Any

import click

from ..io.output import atomic_write, check_cache_folder, check_outputs, json_text
from .common import (
    EXIT_CODES_HELP,
    MOTION,
    PLOT,
    REPORT,
    TABLE,
    check_kinds,
    finish,
    note_matching,
    pose_summary,
    read_motion,
    refuse_stdin_twice,
    short,
    stderr,
    stdout_console,
)
from .options import (
    JOBS_HELP,
    analysis_options,
    common_joints_option,
    dask_options,
    dask_scheduler,
    force_option,
    landmark_spec,
    landmarks_option,
    map_option,
    match_option,
    memory_option,
    metric_from,
    plot_option,
)
from .types import CORES, FILE_PATH, MAX_JOBS, Integer, Pattern, output_path


def _distance_with_landmarks(
    inputs, list_file, reference, no_align, as_json, as_csv, output, force, landmarks, options
):
    """``distance A B --landmarks ...``: the pair's distance with the warp pinned, and each landmark's residual."""
    from ..operations.comparison import distance as pair_distance

    if list_file or reference or len(inputs) != 2:
        raise click.UsageError("--landmarks compares one pair: give exactly two BVH files")
    if no_align:
        raise click.UsageError("--landmarks pins the time warp; it cannot be used with --no-align")
    if as_csv:
        raise click.UsageError("--landmarks reports a pair: use --json or the table")
    check_kinds((output, REPORT, "the report"))
    check_outputs([output], list(inputs), force=force)
    a, b = (read_motion(path, options["strict"], options["frames"]) for path in inputs)
    result = pair_distance(a, b, metric_from(options), landmarks=landmark_spec(landmarks, None))
    report = result.to_dict(inputs)
    if as_json or output:
        atomic_write(output or "-", json_text(report))
        return
    click.echo(
        f"elastic distance {result.distance:.4f} through {len(result.landmarks)} landmarks "
        f"(unaligned {result.unaligned:.4f}); largest residual "
        f"{max((abs(r) for r in result.residuals), default=0.0):.3g} frames"
    )
    from rich.table import Table

    table = Table(title="landmarks (file frames)", title_justify="left")
    for column in ("label", "first", "second", "residual"):
        table.add_column(column, justify="left" if column == "label" else "right")
    for mark in report["landmarks"]:
        table.add_row(mark["label"], f"{mark['first']:g}", f"{mark['second']:g}", f"{mark['residual_frames']:.3g}")
    stdout_console(highlight=False).print(table)


@click.command(epilog=EXIT_CODES_HELP)
@click.argument("inputs", nargs=-1)
@click.option("--list", "list_file", type=FILE_PATH, help="A file of lines 'path' or 'path<tab or ,>label'.")
@click.option("--reference", type=FILE_PATH, help="Compare this motion with each input instead of all pairs.")
@click.option(
    "--label-pattern",
    type=Pattern(),
    help="Regular expression on file names; group 1 is the label, e.g. 'dataset-2_([^_]+)_'.",
)
@click.option(
    "--nearest",
    type=Integer(min=0),
    default=0,
    help="Only each file's (or the reference's) K nearest neighbours, exactly, computing just the pairs that "
    "proven lower bounds cannot rule out; reports the share of pairs computed (no matrix; not with --csv, --jsonl).",
)
@click.option("--no-align", is_flag=True, help="Unaligned (parametrized) distances only: no time warping.")
@click.option("--json", "as_json", is_flag=True, help="Print the full report as JSON.")
@click.option("--csv", "as_csv", is_flag=True, help="Print the distance matrix as CSV.")
@click.option("-o", "--output", help="Write the report here instead of stdout (.json or .csv by suffix).")
@click.option("--jsonl", type=output_path(), help="Stream every finished pair to this JSON Lines file.")
@click.option("--resume", is_flag=True, help="Continue the run logged in --jsonl; compute only missing pairs.")
@click.option("--cache", "cache_dir", type=click.Path(file_okay=False), help="Keep SRVs here for faster re-runs.")
@click.option("-j", "--jobs", type=Integer(1, MAX_JOBS), default=CORES, show_default="all cores", help=JOBS_HELP)
@dask_options("Run the pairs on the Dask cluster whose scheduler is at this address.")
@click.option(
    "--skip-bad", is_flag=True, help="Skip unreadable files (reported by name) instead of failing before any work."
)
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
@plot_option
@force_option
@map_option
@common_joints_option
@analysis_options
@landmarks_option
@match_option("whole", ("whole", "auto", "window"))
@memory_option
def distance(
    match,
    landmarks,
    inputs,
    list_file,
    reference,
    label_pattern,
    nearest,
    no_align,
    as_json,
    as_csv,
    output,
    jsonl,
    resume,
    cache_dir,
    jobs,
    scheduler,
    dask,
    skip_bad,
    quiet,
    plot_path,
    force,
    joint_map,
    common_joints,
    **options,
):
    """Elastic (reparametrization-invariant) distances between motions whose joints correspond.

    INPUTS are BVH files, folders (searched for *.bvh) or glob patterns. Joints correspond by name and parent, in
    any file order (--map renames them first). Reports the elastic distance, the unaligned SRV distance, for a pair
    each joint's share, and with labels the leave-one-out 1-nearest-neighbour accuracy and confusion matrix.
    """
    from ..batch import Entry, collect_inputs, distance_matrix

    if as_json and as_csv:
        raise click.UsageError("choose one of --json and --csv")
    if resume and not jsonl:
        raise click.UsageError("--resume needs --jsonl FILE")
    scheduler = dask_scheduler(scheduler, dask)
    if nearest and (scheduler or resume):
        raise click.UsageError(
            "--nearest runs on local workers (-j) and does not resume: drop --scheduler/--dask/--resume"
        )
    refuse_stdin_twice([*inputs, reference])
    if cache_dir is not None and "-" in (*inputs, reference):
        raise click.UsageError("--cache keys each file by its bytes, read again; standard input ('-') cannot be")
    if landmarks:
        if match == "window":
            raise click.UsageError("--landmarks pins the whole warp; it cannot be used with --match window")
        _distance_with_landmarks(
            inputs, list_file, reference, no_align, as_json, as_csv, output, force, landmarks, options
        )
        return
    entries = collect_inputs(inputs, list_file, label_pattern)
    if len(entries) + bool(reference) < 2:
        raise click.UsageError("distance needs at least two motions")
    check_kinds((output, TABLE, "the report"), (plot_path, PLOT, "the plot"))
    check_outputs(
        [output, jsonl, plot_path],
        [e.path for e in entries] + [reference, list_file, options["joint_weights"]],
        force=force,
    )
    if cache_dir is not None:
        check_cache_folder(cache_dir)
    if nearest:
        from .library import distance_nearest

        settings = dict(
            options,
            metric=metric_from(options, align=not no_align),
            jobs=jobs,
            cache_dir=cache_dir,
            skip_bad=skip_bad,
            joint_map=joint_map,
            common_joints=common_joints,
            match=match,
        )
        distance_nearest(
            entries, reference, nearest, as_json, as_csv, output, jsonl, plot_path, _progress(quiet), settings
        )
        return
    notes: list[str] = []
    started = time.perf_counter()
    with _progress(quiet) as advance:
        matrix = distance_matrix(
            entries,
            metric_from(options, align=not no_align),
            frame_range=options["frames"],
            reference=Entry(reference) if reference else None,
            jobs=jobs,
            scheduler=scheduler,
            jsonl=jsonl,
            resume=resume,
            cache_dir=cache_dir,
            skip_bad=skip_bad,
            strict=options["strict"],
            warnings=notes,
            on_progress=advance,
            joint_map=joint_map,
            common_joints=common_joints,
            match=match,
        )
    report = matrix.to_dict()
    for name, matching in zip(matrix.names, matrix.matchings):
        note_matching(name, matching)
    for note in notes:
        stderr.print(f"warning: {note}")
    for skipped in report["skipped"]:
        stderr.print(f"skipped: {skipped['error']}")
    pairs = matrix.distance.size if matrix.reference else len(matrix.names) * (len(matrix.names) - 1) // 2
    if matrix.fallbacks:
        stderr.print(
            f"warning: {len(matrix.fallbacks)} of {pairs} pairs were compared without warping: no time warp on the "
            "grid was cheaper than the identity, so their elastic distance is the unaligned one (an upper bound); "
            "they are listed under 'fallbacks' in the JSON report (--json, or -o FILE.json); --exact or a larger "
            "--max-step searches more warps"
        )
    if plot_path:
        from ..pictures.plots import plot_distances

        plot_distances(report, plot_path)
    if output and not (as_json or as_csv):
        as_csv = output.lower().endswith(".csv")
        as_json = not as_csv
    if as_json or as_csv:
        text = matrix.to_csv() if as_csv else json_text(report)
        atomic_write(output or "-", text)
    else:
        _print_distance_tables(report)
    if output and output != "-":
        stderr.print(_batch_summary(output, report, pairs, time.perf_counter() - started))


def _batch_summary(output: str, report: dict, pairs: int, seconds: float) -> str:
    """The stderr line after a batch written to a file: pairs, time, and the 1-NN accuracies when labelled."""
    motions = len(report["files"]) + ("reference" in report)
    line = f"wrote {output}: {pairs} pairs of {motions} motions in {seconds:.1f} s"
    classification = report.get("classification")
    if classification:
        elastic, unaligned = classification["elastic"], classification["unaligned"]
        labelled = sum(map(sum, elastic["confusion"]))
        line += (
            f"; leave-one-out 1-NN {100 * elastic['accuracy']:.1f} % elastic, "
            f"{100 * unaligned['accuracy']:.1f} % unaligned over {labelled} labelled motions"
        )
    return line


class _progress:
    """A rich progress bar on stderr (pairs, rate, ETA), only when stderr is a terminal and not --quiet."""

    def __init__(self, quiet: bool):
        self.enabled = not quiet and stderr.is_terminal
        self.bar: Any = None

    def __enter__(self):
        if not self.enabled:
            return None
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

        self.bar = Progress(
            TextColumn("pairs"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[rate]}"),
            TimeRemainingColumn(),
            console=stderr.console(),
        )
        self.bar.start()
        self.task = self.bar.add_task("pairs", total=None, rate="")
        self.started = None
        return self.advance

    def advance(self, done: int, total: int) -> None:
        import time

        now = time.perf_counter()
        if self.started is None:
            self.started, self.first = now, done
        rate = (done - self.first) / (now - self.started) if now > self.started else 0.0
        self.bar.update(self.task, completed=done, total=total, rate=f"{rate:.1f} pairs/s")

    def __exit__(self, *exc):
        if self.bar:
            self.bar.stop()


def _print_distance_tables(report: dict) -> None:
    from rich.table import Table

    console = stdout_console(highlight=False)
    labels = [short(f) for f in report["files"]]
    if "reference" in report:
        table = Table(title=f"distances from {report['reference']}", title_justify="left")
        for column in ("file", "elastic", "unaligned"):
            table.add_column(column, justify="left" if column == "file" else "right")
        for label, d, u in zip(labels, report["distance"], report["unaligned"]):
            table.add_row(label, f"{d:.4f}", f"{u:.4f}")
        console.print(table)
        return
    if len(labels) <= 8:
        for key, title in (("distance", "elastic distance (symmetric)"), ("unaligned", "unaligned SRV distance d_P")):
            table = Table(title=title, title_justify="left")
            table.add_column("")
            for label in labels:
                table.add_column(label, justify="right")
            for label, row in zip(labels, report[key]):
                table.add_row(label, *(f"{v:.4f}" for v in row))
            console.print(table)
    else:
        click.echo(
            f"{len(labels)} motions, {len(labels) * (len(labels) - 1) // 2} pairs; use --json or --csv for the matrices"
        )
    _print_windows(report, labels, console)
    if "pair" in report:
        table = Table(
            title=f"per-joint share of the squared distance ({labels[1]} warped onto {labels[0]})", title_justify="left"
        )
        for column in ("joint", "squared", "share"):
            table.add_column(column, justify="left" if column == "joint" else "right")
        for row in report["pair"]["per_joint"][:12]:
            table.add_row(row["joint"], f"{row['squared']:.4g}", f"{100 * row['share']:.1f}%")
        console.print(table)
    for name, summary in report.get("classification", {}).items():
        click.echo(
            f"leave-one-out 1-NN accuracy ({name}): {100 * summary['accuracy']:.1f}% over "
            f"{sum(map(sum, summary['confusion']))} labelled motions"
        )
    for item in report.get("nearest", []):
        click.echo(
            f"{short(item['file'])}: "
            + ", ".join(f"{short(n['file'])} {n['distance']:.4f}" for n in item["neighbours"])
        )


def _print_windows(report: dict, labels: list[str], console) -> None:
    """The window-matched pairs: whose window, in file frames and seconds (at most 20 rows; all in --json)."""
    windows = report.get("windows", [])
    if not windows:
        return
    title = f"windows ({len(windows)} window-matched pairs; the shorter motion against a window of the longer)"
    from rich.table import Table

    table = Table(title=title, title_justify="left")
    for column in ("pair", "window of", "file frames", "seconds"):
        table.add_column(column, justify="left" if column in ("pair", "window of") else "right")
    reference = short(report["reference"]) if "reference" in report else None
    for row in windows[:20]:
        first = reference if row["i"] < 0 else labels[row["i"]]
        pair = (first, labels[row["j"]])
        table.add_row(
            f"{pair[0]} / {pair[1]}",
            pair[0] if row["motion"] == "first" else pair[1],
            f"{row['start_frame']:.1f}-{row['stop_frame']:.1f}",
            f"{row['start_seconds']:.3f}-{row['stop_seconds']:.3f}" + (" (min)" if row["minimum_enforced"] else ""),
        )
    console.print(table)


@click.command(epilog=EXIT_CODES_HELP)
@click.argument("reference", type=click.Path(dir_okay=False))
@click.argument("moving", type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, help="The retimed MOVING motion as BVH ('-' for stdout).")
@click.option("--warp", "warp_path", help="Write the warp (fractional frame of MOVING per frame of REFERENCE) as JSON.")
@click.option("--json", "as_json", is_flag=True, help="Print the warp report as JSON on stdout.")
@force_option
@plot_option
@map_option
@common_joints_option
@analysis_options
@landmarks_option
@click.option("--footplants", is_flag=True, help="Hold MOVING's planted feet still in the retimed motion.")
@match_option("whole", ("whole", "window"))
@memory_option
def align(
    reference, moving, output, warp_path, as_json, force, plot_path, joint_map, common_joints, landmarks, footplants,
    match, **options,
):  # fmt: skip
    """Retime MOVING onto REFERENCE's frames by the optimal elastic time warp.

    The output is written in REFERENCE's layout (joint order, channels, offsets), MOVING read through the joint
    correspondence; with --common-joints, in MOVING's own.
    """
    from ..io.bvh import write_bvh
    from ..operations.alignment import align as align_motions

    if as_json and output == "-":
        raise click.UsageError("--json and -o - would both use stdout")
    refuse_stdin_twice([reference, moving])
    check_kinds((output, MOTION, "the motion"), (warp_path, REPORT, "the warp"), (plot_path, PLOT, "the plot"))
    check_outputs([output, warp_path, plot_path], [reference, moving, options["joint_weights"]], force=force)
    alignment = align_motions(
        read_motion(reference, options["strict"], options["frames"]),
        read_motion(moving, options["strict"], options["frames"]),
        metric_from(options),
        joint_map=joint_map,
        common_joints=common_joints,
        landmarks=landmark_spec(landmarks, None),
        footplants=footplants,
        match=match,
    )
    note_matching(moving, alignment.matching, reference)
    write_bvh(alignment.motion, output)
    report = alignment.to_dict()
    window = ""
    if alignment.window is not None:  # in file frames of the motion whose window it is
        first, last = report["window"]["start_frame"], report["window"]["stop_frame"]
        begin, end = report["window"]["start_seconds"], report["window"]["stop_seconds"]
        whose = reference if alignment.window.axis == 0 else moving
        window = f"; window of {whose}: file frames {first:.1f}-{last:.1f} ({begin:.3f}-{end:.3f} s)"
    finish(
        report,
        warp_path,
        plot_path and "plot_warp",
        plot_path,
        as_json,
        f"aligned {moving} onto {reference}: {alignment.motion.frame_count} frames at "
        f"{alignment.motion.fps:.6g} fps; distance {alignment.before:.4f} before, {alignment.after:.4f} after"
        + window
        + pose_summary({"pose_change": {"moving": report["pose_change"]}}, ("moving",)),
    )

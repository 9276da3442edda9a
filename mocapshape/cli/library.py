"""Library-scale commands: ``distance LIB --nearest K`` (exact neighbours by lower bounds, without the full matrix),
``index`` (a persistent index of a library) and ``query`` (neighbours of clips from an index)."""

import click

from ..io.output import atomic_write, check_outputs, json_text
from .common import EXIT_CODES_HELP, short, stderr
from .options import JOBS_HELP, analysis_options, common_joints_option, force_option, map_option, metric_from
from .types import CORES, FILE_PATH, MAX_JOBS


def print_neighbours(report: dict) -> None:
    """The neighbour lists, the pairs computed and the 1-NN accuracy, as text on stdout."""
    pairs = report["pairs"]
    click.echo(
        f"{len(report['nearest'])} queries, {report['k']} nearest among {len(report['files'])} motions: "
        f"{pairs['computed']:,} of {pairs['total']:,} pairs computed ({100 * pairs['fraction']:.1f}%)"
    )
    for item in report["nearest"]:
        click.echo(
            f"{short(item['file'])}: "
            + ", ".join(f"{short(n['file'])} {n['distance']:.4f}" for n in item["neighbours"])
        )
    for name, summary in report.get("classification", {}).items():
        click.echo(
            f"leave-one-out 1-NN accuracy ({name}): {100 * summary['accuracy']:.1f}% over "
            f"{sum(map(sum, summary['confusion']))} labelled motions"
        )


def distance_nearest(entries, reference, nearest, as_json, as_csv, output, jsonl, plot_path, progress, options):
    """``distance ... --nearest K``: the exact K nearest neighbours, computing only the pairs the bounds leave."""
    from ..batch import Entry
    from ..batch.nearest import nearest as nearest_neighbours

    if as_csv or (output and output.lower().endswith(".csv")):
        raise click.UsageError("--nearest reports neighbour lists, not a matrix: use --json or the table")
    if jsonl:
        raise click.UsageError("--nearest computes only some pairs: it cannot stream them to --jsonl")
    if plot_path:
        raise click.UsageError("--plot draws the full matrix: use it without --nearest")
    notes: list[str] = []
    with progress as advance:
        found = nearest_neighbours(
            entries,
            nearest,
            options["metric"],
            frame_range=options["frames"],
            reference=Entry(reference) if reference else None,
            jobs=options["jobs"],
            cache_dir=options["cache_dir"],
            skip_bad=options["skip_bad"],
            strict=options["strict"],
            warnings=notes,
            on_progress=advance,
            joint_map=options["joint_map"],
            common_joints=options["common_joints"],
            match=options["match"],
        )
    report = found.to_dict()
    for note in notes:
        stderr.print(f"warning: {note}")
    for skipped in report["skipped"]:
        stderr.print(f"skipped: {skipped['error']}")
    if found.fallbacks:
        stderr.print(
            f"warning: {len(found.fallbacks)} pairs kept the identity warp (no grid path was cheaper); "
            "see 'fallbacks' in the JSON report"
        )
    if as_json or output:
        atomic_write(output or "-", json_text(report))
    else:
        print_neighbours(report)


ANALYSIS = (  # the analysis options that make the metric and the frame range
    *("frames", "joints", "exclude", "joint_weights", "geometry", "heading", "analysis_rate", "cutoff"),
    *("translation_weight", "max_step", "exact"),
)


@click.command("index", epilog=EXIT_CODES_HELP)
@click.argument("inputs", nargs=-1)
@click.option("-o", "--output", required=True, help="The index file to write (e.g. lib.msi).")
@click.option("--list", "list_file", type=FILE_PATH, help="A file of lines 'path' or 'path<tab or ,>label'.")
@click.option("--label-pattern", help="Regular expression on file names; group 1 is the label.")
@click.option("-j", "--jobs", type=click.IntRange(1, MAX_JOBS), default=CORES, show_default="all cores", help=JOBS_HELP)
@click.option("--skip-bad", is_flag=True, help="Skip unreadable files (reported by name) instead of failing.")
@force_option
@map_option
@common_joints_option
@analysis_options
def index_command(inputs, output, list_file, label_pattern, jobs, skip_bad, force, joint_map, common_joints, **options):
    """Prepare a library once and write it as an index: the SRVs, their lower-bound summaries, the metric and the
    package version (a versioned .npz file; see README). INPUTS are BVH files, folders, archives or patterns, as
    for distance; 'mocapshape query' answers from the index."""
    from ..batch import collect_inputs
    from ..batch.index import build_index

    entries = collect_inputs(inputs, list_file, label_pattern)
    if not entries:
        raise click.UsageError("index needs at least one motion")
    check_outputs([output], [e.path for e in entries] + [list_file, options["joint_weights"]], force=force)
    notes: list[str] = []
    index = build_index(
        entries,
        output,
        metric_from(options),
        frame_range=options["frames"],
        jobs=jobs,
        skip_bad=skip_bad,
        strict=options["strict"],
        warnings=notes,
        joint_map=joint_map,
        common_joints=common_joints,
    )
    for note in notes:
        stderr.print(f"warning: {note}")
    stderr.print(
        f"{output}: {len(index.names)} clips indexed ({index.metric.geometry}, heading {index.metric.heading})"
    )


@click.command("query", epilog=EXIT_CODES_HELP)
@click.argument("index_path", metavar="INDEX", type=click.Path(dir_okay=False))
@click.argument("clips", nargs=-1, required=True)
@click.option("--top", type=click.IntRange(min=1), default=5, show_default=True, help="Neighbours per clip.")
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON.")
@click.option("-o", "--output", help="Write the JSON report here instead of stdout.")
@click.option("-j", "--jobs", type=click.IntRange(1, MAX_JOBS), default=1, show_default=True, help=JOBS_HELP)
@analysis_options
def query_command(index_path, clips, top, as_json, output, jobs, **options):
    """The TOP nearest clips of the INDEX to each CLIP (BVH files or archive members), exactly, computing only the
    pairs the lower bounds cannot rule out. The index's metric and frame range are used; analysis options, if
    given, must be the index's (a mismatch is one error)."""
    from ..batch.index import load_index, query_index

    context = click.get_current_context()
    given = [n for n in ANALYSIS if context.get_parameter_source(n) == click.core.ParameterSource.COMMANDLINE]
    check_outputs([output], [index_path, *clips])
    index = load_index(index_path, metric_from(options) if given else None)
    if given and "frames" in given and tuple(options["frames"]) != tuple(index.frame_range or (None, None)):
        raise click.UsageError(f"--frames {options['frames']} is not the index's frame range {index.frame_range}")
    notes: list[str] = []
    found = query_index(index, list(clips), top, jobs=jobs, strict=options["strict"], warnings=notes)
    for note in notes:
        stderr.print(f"warning: {note}")
    report = found.to_dict()
    report["index"] = str(index_path)
    if as_json or output:
        atomic_write(output or "-", json_text(report))
    else:
        print_neighbours(report)

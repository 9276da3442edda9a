"""Library-scale commands: ``distance LIB --nearest K`` (exact neighbours by lower bounds, without the full matrix),
``index`` (a persistent index of a library) and ``query`` (neighbours of clips from an index)."""

import click

from ..io.output import atomic_write, json_text
from .common import short, stderr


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

"""Commands for long takes: cycles (gait cycles or repetitions of a take) and search (the K best windows of takes
for a query clip, by elastic distance)."""

from pathlib import Path

import click

from ..io.output import atomic_write, check_outputs, json_text
from .common import EXIT_CODES_HELP, read_motion, short, stderr, stdout_console
from .options import (
    JOBS_HELP,
    analysis_options,
    dask_options,
    dask_scheduler,
    force_option,
    map_option,
    metric_from,
    plot_option,
    strict_option,
)
from .types import FRAMES, MAX_JOBS

LENGTH_HELP = "seconds (1.5 or 1.5s), or a multiple of the query's duration (0.5x)"


def _format_choice(as_json: bool, as_csv: bool, output: str | None) -> tuple[bool, bool]:
    """(json, csv): at most one of the flags; with only ``-o``, by its suffix."""
    if as_json and as_csv:
        raise click.UsageError("choose one of --json and --csv")
    if output and not (as_json or as_csv):
        as_csv = output.lower().endswith(".csv")
        as_json = not as_csv
    return as_json, as_csv


def _folder(path: str | None) -> Path | None:
    """A --write folder: it must exist (exit 73 otherwise, before any work)."""
    if path is None:
        return None
    from ..errors import OutputError

    folder = Path(path)
    if not folder.is_dir():
        raise OutputError(f"{path}: cannot write, not an existing folder")
    return folder


@click.command(name="cycles", epilog=EXIT_CODES_HELP)
@click.argument("source", type=click.Path(dir_okay=False))
@click.option(
    "--foot",
    type=click.Choice(["auto", "left", "right", "both"]),
    default="auto",
    show_default=True,
    help="Whose footstrikes bound the gait cycles: the foot with more cycles, one foot, or both.",
)
@click.option("--json", "as_json", is_flag=True, help="Print the cycles as JSON.")
@click.option("--csv", "as_csv", is_flag=True, help="Print one row per cycle.")
@click.option("-o", "--output", help="Write the JSON or CSV here instead of stdout.")
@click.option("--write", "write_dir", type=click.Path(file_okay=False), help="Write each cycle as a BVH here.")
@click.option("--range", "--frames", "frame_range", type=FRAMES, help="Use frames START:END (1: drops a T-pose).")
@strict_option
@force_option
@plot_option
def cycles_command(source, foot, as_json, as_csv, output, write_dir, frame_range, strict, force, plot_path):
    """Cycles of SOURCE: gait cycles from footstrike to footstrike of one foot, or (without contacts) the take's
    repetitions by elastic self-similarity, each with its seam cost (degrees) as a quality figure.

    Frames are 0-based file frames, cycles START:STOP with STOP exclusive (the next cycle's first frame); seconds
    are times of the file.
    """
    from ..io.bvh import write_bvh
    from ..takes.cycles import cycles

    as_json, as_csv = _format_choice(as_json, as_csv, output)
    check_outputs([output, plot_path], [source], force=force)
    folder = _folder(write_dir)
    motion = read_motion(source, strict, frame_range)
    found = cycles(motion, foot=foot)
    report = found.to_dict()
    if plot_path:
        from ..pictures.plots import plot_cycles

        plot_cycles(report, plot_path)
    if folder is not None:
        for row, piece in zip(found.rows(), found.motions(motion)):
            side = f"_{row['foot']}" if row["foot"] else ""
            write_bvh(piece, folder / f"{short(source)}_cycle{row['cycle']:03d}{side}.bvh")
    if as_json or as_csv:
        atomic_write(output or "-", found.to_csv() if as_csv else json_text(report))
        return
    from rich.table import Table

    click.echo(f"{source}: {len(found)} cycles ({found.reason})")
    table = Table(show_edge=False, pad_edge=False)
    for column in ("cycle", "foot", "frames", "seconds", "duration", "seam (deg)"):
        table.add_column(column, justify="left" if column == "foot" else "right")
    for row in report["cycles"]:
        table.add_row(
            str(row["cycle"]),
            row["foot"] or "-",
            f"{row['start_frame']}:{row['stop_frame']}",
            f"{row['start_seconds']:.2f}-{row['stop_seconds']:.2f}",
            f"{row['seconds']:.2f}",
            f"{row['seam_degrees']:.1f}",
        )
    if report["cycles"]:
        stdout_console(highlight=False).print(table)


@click.command(name="search", epilog=EXIT_CODES_HELP)
@click.argument("query", type=click.Path(dir_okay=False))
@click.argument("takes", nargs=-1, type=click.Path(dir_okay=False))
@click.option("--query", "more_queries", multiple=True, type=click.Path(dir_okay=False), help="Another query.")
@click.option("--top", "-k", "top", type=click.IntRange(min=1), default=5, show_default=True, help="Matches per query.")
@click.option("--min-length", default="0.5x", show_default=True, help=f"Shortest window: {LENGTH_HELP}.")
@click.option("--max-length", default="2x", show_default=True, help=f"Longest window: {LENGTH_HELP}.")
@click.option(
    "--overlap",
    type=click.FloatRange(0, 1),
    default=0.1,
    show_default=True,
    help="Share of the query's duration two matches in one take may share (the exclusion zone).",
)
@click.option("--json", "as_json", is_flag=True, help="Print the matches as JSON.")
@click.option("--csv", "as_csv", is_flag=True, help="Print one row per match.")
@click.option("--warp", "with_warp", is_flag=True, help="Include each match's warp in the JSON.")
@click.option("-o", "--output", help="Write the JSON or CSV here instead of stdout.")
@click.option("--write", "write_dir", type=click.Path(file_okay=False), help="Write each match as a BVH here.")
@click.option("--retime", is_flag=True, help="With --write: each match retimed onto its query's frames.")
@click.option("--no-prune", is_flag=True, help="Solve every candidate (the same matches, slower).")
@click.option("-j", "--jobs", type=click.IntRange(1, MAX_JOBS), default=1, show_default=True, help=JOBS_HELP)
@dask_options("Search the takes on the Dask cluster whose scheduler is at this address.")
@map_option
@force_option
@plot_option
@analysis_options
def search_command(
    query, takes, more_queries, top, min_length, max_length, overlap, as_json, as_csv, with_warp, output, write_dir,
    retime, no_prune, jobs, scheduler, dask, joint_map, force, plot_path, **options,
):  # fmt: skip
    """The TOP best windows of the TAKEs for QUERY (and each --query), by elastic distance: open begin and open
    end on each take, the query's ends fixed, the metric of `distance` (free heading by default).

    Windows last --min-length to --max-length (default 0.5 to 2 times the query's duration); two matches in one
    take share at most --overlap of the query's duration. A take shorter than the shortest window is skipped with
    a warning. Frames are 0-based file frames of each take, START:STOP with STOP exclusive. Takes are searched one
    after another, on -j local workers, or on Dask (--dask local, --scheduler): one take per task, the same matches.
    """
    from ..takes.engine import search

    if not takes:
        raise click.UsageError("give a QUERY and at least one TAKE to search")
    if retime and not write_dir:
        raise click.UsageError("--retime retimes what --write writes: give --write DIR")
    scheduler = dask_scheduler(scheduler, dask)
    as_json, as_csv = _format_choice(as_json, as_csv, output)
    queries = [query, *more_queries]
    check_outputs([output, plot_path], [*queries, *takes], force=force)
    folder = _folder(write_dir)
    frames, strict = options["frames"], options["strict"]
    query_motions = [read_motion(path, strict, frames) for path in queries]
    targets = [read_motion(path, strict, frames) for path in takes] if frames or strict else list(takes)
    found = search(
        query_motions,
        targets,
        k=top,
        metric=metric_from(options),
        min_length=min_length,
        max_length=max_length,
        overlap=overlap,
        joint_map=joint_map,
        prune=not no_prune,
        jobs=jobs,
        scheduler=scheduler,
    )
    for note in found.skipped:
        stderr.print(f"warning: {note}")
    if plot_path:
        _plot(found, plot_path)
    if folder is not None:
        _write(found, query_motions, targets, folder, retime, options)
    if as_json or as_csv:
        atomic_write(output or "-", found.to_csv() if as_csv else json_text(found.to_dict(with_warp)))
        return
    from rich.table import Table

    table = Table(show_edge=False, pad_edge=False)
    for column in ("query", "rank", "take", "frames", "seconds", "distance", "heading (deg)"):
        table.add_column(column, justify="left" if column in ("query", "take") else "right")
    for match in found:
        row = match.to_dict()
        table.add_row(
            short(match.query),
            str(match.rank),
            short(match.take),
            f"{match.start_frame}:{match.stop_frame}",
            f"{match.start_seconds:.2f}-{match.stop_seconds:.2f}",
            f"{match.distance:.4f}",
            f"{row['heading_angle_degrees']:.1f}",
        )
    stdout_console(highlight=False).print(table)
    stderr.print(f"{len(found)} matches; {found.pruned:.0%} of the screen's candidates pruned by the lower bound")


def _plot(found, path) -> None:
    """The first query's profile along each take it was searched in (at most 8: those with its best matches)."""
    from ..pictures.plots import plot_search

    profiles = [p for p in found.profiles if p.query_index == 0 and not p.skipped]
    best = {m.take_index: m.distance for m in reversed([m for m in found if m.query_index == 0])}
    profiles.sort(key=lambda p: best.get(p.take_index, float("inf")))
    panels = []
    for profile in profiles[:8]:
        matches = [m.to_dict() for m in found if m.query_index == 0 and m.take_index == profile.take_index]
        take = profile.take or f"take {profile.take_index}"
        panels.append({"take": take, "query": found.settings["queries"][0], "seconds": profile.seconds.tolist(),
                       "values": profile.values.tolist(), "matches": matches})  # fmt: skip
    plot_search(panels, path)


def _write(found, queries, takes, folder: Path, retime: bool, options) -> None:
    """Each match cut from its take (retimed onto its query with ``retime``) as ``<query>_<rank>_<take>_<frames>``."""
    from ..io.bvh import as_motion, write_bvh
    from ..operations.alignment import align

    cache = {}
    for match in found:
        if match.take_index not in cache:
            cache[match.take_index] = as_motion(takes[match.take_index])
        take = cache[match.take_index]
        first = take.first_frame
        piece = take.frames(match.start_frame - first, match.stop_frame - first)
        if retime:
            piece = align(queries[match.query_index], piece, metric_from(options)).motion
        name = f"{short(match.query)}_{match.rank}_{short(match.take)}_{match.start_frame}-{match.stop_frame}.bvh"
        write_bvh(piece, folder / name)

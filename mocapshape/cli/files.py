"""Commands on files: info, convert (rename, reorder, mirror, resample, export positions), concat."""

import sys

import click

from ..errors import MocapshapeError, MotionDataError, listed
from ..io.export import EXPORT_SUFFIXES
from ..io.output import atomic_write, check_outputs, json_text
from ..limits import FPS_RANGE, MAX_FRAME_TIME, MAX_FRAMES
from ..model.joint_presets import PRESETS
from .common import (
    EXIT_CODES_HELP,
    MOTION,
    REPORT,
    check_kinds,
    pose_summary,
    read_motion,
    refuse_stdin_twice,
    stderr,
    stdout_console,
)
from .options import force_option, memory_option, strict_option
from .types import EULER_ORDER, FRAMES, JointMapOption, LibraryChoice, Number, output_path


@click.command(epilog=EXIT_CODES_HELP)
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print JSON instead of tables.")
@strict_option
def info(files, as_json, strict):
    """Show skeleton, channels, frames and timing of BVH FILES."""
    from ..io.bvh import read_bvh
    from ..io.export import describe

    refuse_stdin_twice(files)
    reports, worst = [], 0
    for path in files:
        notes: list[str] = []
        try:
            reports.append(describe(read_bvh(path, strict=strict, warnings=notes), notes))
        except MocapshapeError as error:
            stderr.print(f"Error: {error}")
            reports.append({"file": path, "error": str(error)})
            worst = max(worst, error.exit_code)
    if as_json:
        click.echo(json_text(reports), nl=False)
    else:
        console = stdout_console(highlight=False)
        for report in reports:
            if "error" not in report:
                click.echo(
                    f"{report['file']}: {report['joints']} joints, {report['channels']} channels, "
                    f"{report['frames']} frames at {report['fps']:.6g} fps "
                    f"(frame time {report['frame_time']!r} s), {report['duration']:.3f} s"
                )
                for warning in report["warnings"]:
                    click.echo(f"  warning: {warning}")
                console.print(_info_table(report))
    if worst:
        sys.exit(worst)


def _info_table(report: dict):
    from rich.table import Table

    table = Table()
    for column in ("joint", "parent", "position", "rotation", "offset"):
        table.add_column(column, overflow="fold")
    for joint in report["skeleton"]:
        position = "".join(name[0] for name in joint["channels"] if name.endswith("position"))
        table.add_row(
            joint["name"],
            joint["parent"] or "-",
            position or "-",
            joint["rotation_order"] or "-",
            " ".join(f"{v:.6g}" for v in joint["offset"]),
        )
    return table


@click.command(epilog=EXIT_CODES_HELP)
@click.argument("source", type=click.Path(dir_okay=False))
@click.option(
    "-o", "--output", required=True, help=f"BVH file, '-' for stdout, or positions as {', '.join(EXPORT_SUFFIXES)}."
)
@click.option(
    "--range",
    "--frames",
    "frames",
    type=FRAMES,
    help="Keep frames START:END (0-based, END exclusive), e.g. 1: to drop a T-pose.",
)
@click.option(
    "--map",
    "joint_map",
    type=JointMapOption(),
    metavar="FILE|PRESET",
    help=f"Rename joints: a JSON {{old: new}} or CSV old,new file, or a preset ({', '.join(PRESETS)}) to rename into.",
)
@click.option(
    "--euler-order", type=EULER_ORDER, help="Write every three-axis joint's rotations in this order, e.g. ZXY."
)
@click.option(
    "--mirror",
    type=click.Choice(["auto", "X", "Y", "Z"], case_sensitive=False),
    is_flag=False,
    flag_value="auto",
    help="Swap left and right (partners from the tree's symmetry, names breaking ties) and reflect through the world "
    "plane normal to this axis (default: the body's lateral axis, from the rest pose's left and right offsets).",
)
@click.option(
    "--fps",
    type=Number(*FPS_RANGE),
    help=f"Resample to this frame rate, {FPS_RANGE[0]:g} to {FPS_RANGE[1]:,.0f} (on the group; see --interpolation).",
)
@click.option(
    "--interpolation",
    type=LibraryChoice("..model.editing", "INTERPOLATIONS"),
    default="cubic",
    show_default=True,
    help="For --fps: cubic Hermite on the group (through every frame) or linear (slerp).",
)
@strict_option
@force_option
@memory_option
def convert(source, output, frames, joint_map, euler_order, mirror, fps, interpolation, strict, force):
    """Rewrite SOURCE through mocapshape's reader and writer (optionally renamed, reordered, mirrored, resampled,
    in that order), or export world joint positions."""
    from ..io.bvh import write_bvh
    from ..io.export import export_positions
    from ..model.editing import mirror as mirror_motion
    from ..model.editing import renamed, resample, with_euler_order
    from ..model.joint_maps import preset_map

    if joint_map == "auto":
        raise click.UsageError("--map auto needs two motions; give a file or a preset to convert")
    check_outputs([output], [source], force=force)  # an input is never overwritten, whatever its kind
    check_kinds((output, MOTION + EXPORT_SUFFIXES, "a motion or its positions"))
    motion = read_motion(source, strict, frames)
    if joint_map:
        mapping = preset_map(joint_map, motion.skeleton.joint_names) if isinstance(joint_map, str) else joint_map
        missing = [name for name in mapping if name not in motion.skeleton.joint_names]
        if missing:
            where = joint_map if isinstance(joint_map, str) else getattr(joint_map, "source", "") or "--map"
            raise MotionDataError(f"{where}: names {len(missing)} joints {source} does not have: {listed(missing)}")
        motion = renamed(motion, mapping)
    if euler_order:
        motion = with_euler_order(motion, euler_order)
    if mirror:
        motion = mirror_motion(motion, None if mirror == "auto" else "XYZ".index(mirror.upper()))
    if fps:
        motion = resample(motion, fps, interpolation=interpolation)
    if output.lower().endswith(EXPORT_SUFFIXES):
        export_positions(motion, output)
    else:
        write_bvh(motion, output)


@click.command(epilog=EXIT_CODES_HELP)
@click.argument("sources", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, help="The concatenated BVH ('-' for stdout).")
@click.option(
    "--root",
    type=click.Choice(["continue", "keep"]),
    default="continue",
    show_default=True,
    help="continue: move each clip along the floor to start where the previous one ends; keep: as captured.",
)
@click.option(
    "--map",
    "joint_map",
    type=JointMapOption(),
    metavar="FILE|PRESET|auto",
    help="Rename the later clips' joints into the first's.",
)
@strict_option
@force_option
@click.option(
    "--transition",
    type=Number(minimum=0, maximum=MAX_FRAME_TIME * MAX_FRAMES),
    default=0.0,
    show_default=True,
    help="Seconds over which each clip's start overlaps the previous clip's end, played as the elastic transition "
    "from one into the other (0: a cut).",
)
@click.option(
    "--report",
    "report_path",
    type=output_path(),
    help="Write the seams' report (JSON: frames, footplants, pose change against both clips).",
)
@memory_option
def concat(sources, output, root, joint_map, strict, force, transition, report_path):
    """Play SOURCES one after another, in the first one's skeleton and frame rate.

    Joints correspond by name and parent (--map renames them); a clip of another layout is read through the
    correspondence (its translations scaled by the ratio of leg lengths), one of another frame rate is resampled.
    With --transition the seams are blended (see blend --transition) and the result is shorter by the overlaps.
    """
    from ..io.bvh import write_bvh
    from ..operations.concat import concatenate_with_seams

    if len(sources) < 2:
        raise click.UsageError("concat needs at least two clips")
    refuse_stdin_twice(sources)
    check_kinds((output, MOTION, "the motion"), (report_path, REPORT, "the report"))
    check_outputs([output, report_path], list(sources), force=force)
    motions = [read_motion(path, strict) for path in sources]
    result = concatenate_with_seams(motions, root=root, transition=transition, joint_map=joint_map)
    joined = result.motion
    write_bvh(joined, output)
    if report_path:
        atomic_write(report_path, json_text({"sources": list(sources), "output": output, **result.to_dict()}))
    if output != "-":
        seams = "".join(
            f"; seam {seam['start_frame']}:{seam['stop_frame']}" + pose_summary(seam, ("first", "second"))
            for seam in result.seams
        )
        stderr.print(
            f"wrote {output}: {joined.frame_count} frames at {joined.fps:.6g} fps from {len(sources)} clips{seams}"
        )

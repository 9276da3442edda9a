"""Commands that make new motion: blend (along the elastic SRV geodesic, or a transition) and close (a seamless
loop). Each reads its inputs, makes one library call, writes the motion and prints the summary and report."""

from dataclasses import replace

import click

from ..io.output import atomic_write, check_outputs, json_text
from ..limits import FPS_RANGE, MAX_FRAMES
from .common import (
    EXIT_CODES_HELP,
    MOTION,
    PLOT,
    REPORT,
    Failure,
    check_kinds,
    finish,
    note_matching,
    pose_summary,
    read_motion,
    refuse_stdin_twice,
    stderr,
)
from .options import (
    blend_footplant_options,
    common_joints_option,
    force_option,
    landmark_spec,
    map_option,
    memory_option,
    plot_option,
    rebuilt_geometry_option,
    strict_option,
)
from .types import FRAMES, MAX_ITERATIONS, Integer, LibraryChoice, Number, output_path


def _transition_fractions(fractions, feet) -> tuple:
    """The fractions to blend: the --weight values, or one transition (window or weight curve)."""
    from ..operations.transitions import read_weight_curve

    chosen = [name for name in ("transition", "weights_curve") if feet[name]]
    if len(chosen) > 1:
        raise click.UsageError("choose one of --transition and --weights-curve")
    if not chosen:
        return tuple(fractions)
    source = click.get_current_context().get_parameter_source("fractions")
    if source is not None and source.name != "DEFAULT":
        raise click.UsageError("--transition and --weights-curve replace --weight; give only one of them")
    if feet["weights_curve"]:
        return (read_weight_curve(feet["weights_curve"]),)
    return (feet["transition"],)


def _weight_name(weight) -> str:
    return f"{weight:g}" if isinstance(weight, float) else "transition"


def _feet_summary(inputs, output) -> str:
    """'; feet: sliding ...' for the stderr summary line ('' without feet)."""
    if not output or not inputs.get("first") or not inputs.get("second"):
        return ""
    a, b = inputs["first"], inputs["second"]
    return (
        f"; feet sliding {output['sliding_percent_of_contact']:.0f} % of contact frames (inputs "
        f"{a['sliding_percent_of_contact']:.0f} %, {b['sliding_percent_of_contact']:.0f} %), contact "
        f"{output['contact_time_percent']:.0f} % (inputs {a['contact_time_percent']:.0f} %, "
        f"{b['contact_time_percent']:.0f} %), penetration {output['penetration_max_percent_body_height']:.2f} % "
        "of body height"
    )


def _blend_report_out(report, feet, outputs) -> None:
    if feet["as_json"] and "-" in outputs:
        raise click.UsageError("--json and -o - would both use stdout")
    if feet["report_path"]:
        atomic_write(feet["report_path"], json_text(report))
    if feet["as_json"]:
        click.echo(json_text(report), nl=False)


def _loop_window_summary(report) -> str:
    """The loop window, its seam and the pose change, for close's stderr line."""
    if "window" not in report:
        return ""
    window, seam, change = report["window"], report["seam"], report["pose_change"]
    what = {
        "contacts": f"{window['cycles']} gait cycle{'s' if window['cycles'] != 1 else ''} of the {window['foot']} foot",
        "self-similarity": "a repetition by self-similarity",
        "range": "--range",
    }.get(window["method"], window["reason"] if window["method"] == "whole" else window["method"])
    return (
        f"; loop window frames {window['start_frame']}:{window['stop_frame']} ({window['start_seconds']:.2f}-"
        f"{window['stop_seconds']:.2f} s, {what}); seam step {seam['step_degrees']:.1f} deg (input's 99th "
        f"percentile {seam['input_step_p99_degrees']:.1f}); "
        f"pose change mean {change['mean_degrees']:.1f}, max {change['max_degrees']:.1f} deg"
    )


def _loop_feet_summary(feet) -> str:
    if not feet:
        return ""
    before, after = feet["input"], feet["output"]
    return (
        f"; feet sliding {before['sliding_percent_of_contact']:.0f} % -> {after['sliding_percent_of_contact']:.0f} % "
        f"of contact frames, penetration {after['penetration_max_percent_body_height']:.2f} % of body height"
    )


@click.command(epilog=EXIT_CODES_HELP)
@click.argument("first", type=click.Path(dir_okay=False))
@click.argument("second", type=click.Path(dir_okay=False))
@click.option(
    "-w",
    "--weight",
    "--fraction",
    "fractions",
    type=Number(minimum=0, maximum=1),
    multiple=True,
    default=(0.5,),
    show_default=True,
    help="Blend fraction s (0 gives FIRST, 1 SECOND); repeat for a series.",
)
@click.option(
    "-o",
    "--output",
    required=True,
    help="Output BVH; with several weights it must contain {w}, e.g. out_{w}.bvh ('-' for one weight).",
)
@click.option("--no-align", is_flag=True, help="Plain SRV geodesic, without elastic time alignment.")
@rebuilt_geometry_option("Interpolate")
@click.option(
    "--frame-count",
    "frame_count",
    type=Integer(2, MAX_FRAMES),
    help=f"Frame count of the blend, 2 to {MAX_FRAMES:,} (default from the interpolated duration); "
    "--range is the input range.",
)
@click.option("--frames", "deprecated_frames", type=Integer(2, MAX_FRAMES), hidden=True)
@click.option(
    "--fps",
    type=Number(*FPS_RANGE),
    help=f"Frame rate of the blend, {FPS_RANGE[0]:g} to {FPS_RANGE[1]:,.0f} (default FIRST's).",
)
@click.option(
    "--range", "frame_range", type=FRAMES, help="Input range: frames START:END of both inputs (1: drops a T-pose)."
)
@strict_option
@force_option
@click.option(
    "--plot",
    "plot_path",
    type=output_path(),
    help="Also plot each blend's per-frame pose distance to FIRST and SECOND (PNG; with several weights "
    "it must contain {w}).",
)
@blend_footplant_options
@map_option
@common_joints_option
@memory_option
def blend(
    first,
    second,
    fractions,
    output,
    no_align,
    geometry,
    frame_count,
    deprecated_frames,
    fps,
    frame_range,
    strict,
    force,
    plot_path,
    joint_map,
    common_joints,
    **feet,
):
    """Blend FIRST into SECOND along the elastic SRV geodesic (time-aligned first).

    By default the warp passes through both motions' contact events (footstrikes and toe-offs of each foot,
    paired in order) when both show some, and planted feet are held still and on the floor afterwards. The blend
    has FIRST's skeleton; SECOND is read through the joint correspondence (by name and parent, --map to rename),
    its root translation scaled by the ratio of leg lengths so that strides fit; with --common-joints, both are
    restricted to the joints they share first (the blend has FIRST's skeleton without the others).
    """
    from ..io.bvh import write_bvh
    from ..model.metric import Metric
    from ..operations.blending import blend_series

    if deprecated_frames is not None:
        click.echo("warning: blend --frames is deprecated; use --frame-count", err=True)
        if frame_count is not None:
            raise click.UsageError("give the output frame count once: --frame-count (--frames is its old name)")
        frame_count = deprecated_frames
    refuse_stdin_twice([first, second])
    fractions = _transition_fractions(fractions, feet)
    if len(set(fractions)) != len(fractions):
        raise click.UsageError("a --weight is given twice")
    if len(fractions) > 1 and "{w}" not in output:
        raise click.UsageError("with several --weight values, -o must contain {w}, e.g. blend_{w}.bvh")
    if plot_path and len(fractions) > 1 and "{w}" not in plot_path:
        raise click.UsageError("with several --weight values, --plot must contain {w}")
    outputs = [output.replace("{w}", _weight_name(w)) for w in fractions]
    plots = [plot_path.replace("{w}", _weight_name(w)) for w in fractions] if plot_path else []
    _refuse_colliding_names(outputs, fractions)
    if feet["no_landmarks"] and feet["landmarks"]:
        raise click.UsageError("choose one of --landmarks and --no-landmarks")
    check_kinds(
        *((path, MOTION, "the blend") for path in outputs),
        *((path, PLOT, "the plot") for path in plots),
        (feet["report_path"], REPORT, "the report"),
    )
    check_outputs(outputs + plots + [feet["report_path"]], [first, second], force=force)
    series = blend_series(
        read_motion(first, strict, frame_range),
        read_motion(second, strict, frame_range),
        fractions,
        Metric(geometry=geometry, align=not no_align),
        frames=frame_count,
        frame_time=1 / fps if fps else None,
        joint_map=joint_map,
        common_joints=common_joints,
        landmarks=None if feet["no_landmarks"] else landmark_spec(feet["landmarks"], "auto"),
        footplants=not feet["no_footplants"],
    )
    for warning in series.warnings:
        stderr.print(f"warning: {warning}")
    report = series.to_dict(outputs)
    if common_joints:
        note_matching(second, series.plan.matching, first)
    for k, (path, result, w) in enumerate(zip(outputs, series, fractions)):
        motion = result.motion
        write_bvh(motion, path)
        if plots:
            from ..pictures.plots import plot_blend

            shown_first, shown_second = series.plan.inputs
            plot_blend(motion, shown_first, shown_second, plots[k], fraction=w if isinstance(w, float) else None)
        if path != "-":
            stderr.print(
                f"wrote {path}: weight {_weight_name(w)}, {motion.frame_count} frames at {motion.fps:.6g} fps"
                + _feet_summary(report["inputs"], report["blends"][k]["feet"])
                + pose_summary(report["blends"][k], ("first", "second"))
            )
    _blend_report_out(report, feet, outputs)


@click.command(name="close", epilog=EXIT_CODES_HELP)
@click.argument("source", type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, help="The looped motion as BVH ('-' for stdout).")
@click.option(
    "--root",
    type=LibraryChoice("..operations.closing", "ROOT_MODES"),
    default="travel",
    show_default=True,
    help="travel: close the root's vertical position only (a walk walks on when repeated); "
    "closed: close its whole translation (loop in place); free: leave translations open.",
)
@click.option(
    "--up",
    type=click.Choice(["auto", "X", "Y", "Z"]),
    default="auto",
    show_default=True,
    help="Up axis for --root travel (auto: from the motion, centroid to head).",
)
@rebuilt_geometry_option("Close")
@click.option(
    "--keep-last",
    is_flag=True,
    help="Keep the last frame (it repeats the first); by default it is dropped so the loop plays seamlessly.",
)
@click.option(
    "--tolerance",
    type=Number(minimum=0, open_minimum=True),
    default=1e-7,
    show_default=True,
    help="Stop when every joint's closure gap is at most this many radians.",
)
@click.option(
    "--max-iterations",
    type=Integer(0, MAX_ITERATIONS),
    default=2000,
    show_default=True,
    help=f"At most {MAX_ITERATIONS:,}. The flow also stops when the largest gap has not halved over 20 "
    "iterations or cannot shrink at all (it stalls: exit 1, the loop of least gap written).",
)
@click.option("--report", "report_path", help="Write the closing report (iterations, gaps per joint) as JSON.")
@click.option("--json", "as_json", is_flag=True, help="Print the closing report as JSON on stdout.")
@click.option(
    "--range",
    "--frames",
    "frame_range",
    type=FRAMES,
    help="Close exactly frames START:END (1: drops a T-pose); by default the loop window is found.",
)
@click.option(
    "--whole",
    is_flag=True,
    help="Close the whole clip (or --range) as it is; by default the loop window of least seam cost is found "
    "(whole gait cycles, or repetitions) and only it is closed.",
)
@strict_option
@force_option
@plot_option
@click.option("--no-footplants", is_flag=True, help="Leave the loop as the flow made it: do not hold planted feet.")
@memory_option
def close_command(
    source,
    output,
    root,
    up,
    geometry,
    keep_last,
    tolerance,
    max_iterations,
    report_path,
    as_json,
    frame_range,
    whole,
    strict,
    force,
    plot_path,
    no_footplants,
):
    """Close SOURCE into a seamless loop: find the loop window (whole gait cycles whose end best continues into
    their start), then the gradient flow of its SRV onto the closed curves."""
    from ..errors import NotConvergedError
    from ..io.bvh import write_bvh
    from ..model.metric import Metric
    from ..operations.closing import close as close_motion

    if as_json and output == "-":
        raise click.UsageError("--json and -o - would both use stdout")
    check_kinds((output, MOTION, "the loop"), (report_path, REPORT, "the report"), (plot_path, PLOT, "the plot"))
    check_outputs([output, report_path, plot_path], [source], force=force)
    stopped = ""
    try:
        result = close_motion(
            read_motion(source, strict, frame_range),
            Metric(geometry=geometry),
            root=root,
            up=None if up == "auto" else "XYZ".index(up),
            tolerance=tolerance,
            max_iterations=max_iterations,
            keep_last=keep_last,
            footplants=not no_footplants,
            window="whole" if whole or frame_range else "auto",
        )
    except NotConvergedError as error:
        result, stopped = error.result, str(error)
    if frame_range and result.window is not None:
        result = replace(result, window=replace(result.window, method="range", reason="the frames of --range"))
    report = {"source": source, "output": output, "root": root, **result.to_dict()}
    write_bvh(result.motion, output)
    finish(
        report,
        report_path,
        plot_path and "plot_close",
        plot_path,
        as_json,
        f"closed {source} in {result.iterations} iterations: largest joint gap "
        f"{report['max_rotation_error_before']:.3g} -> {report['max_rotation_error_after']:.3g} rad, "
        f"SRV moved {100 * result.relative_change:.2f} %; wrote {result.motion.frame_count} frames"
        + _loop_window_summary(report)
        + _loop_feet_summary(report.get("feet")),
    )
    if not result.converged:
        raise Failure(f"{stopped} (the output was written; see the report)", 1)


def _refuse_colliding_names(outputs: list[str], fractions) -> None:
    """Two weights whose {w} names are one file (0.1 and 0.1000001 both give 0.1): refuse before any work."""
    seen: dict[str, float] = {}
    for name, weight in zip(outputs, fractions):
        if name in seen and name != "-":
            raise Failure(
                f"{name}: is the output of both -w {seen[name]!r} and -w {weight!r} ({{w}} is written with 6 "
                "significant digits); give weights that differ there",
                73,
            )
        seen[name] = weight

"""The render command: stick figures of one or more motions, as an animation or a contact sheet."""

import click

from ..io.output import check_outputs
from ..limits import FPS_RANGE
from .common import EXIT_CODES_HELP, read_motion, refuse_stdin_twice, short, stderr
from .options import force_option, memory_option, strict_option
from .types import FRAMES, Number, Size


@click.command(epilog=EXIT_CODES_HELP)
@click.argument("source", type=click.Path(dir_okay=False))
@click.option(
    "-o",
    "--output",
    required=True,
    help="Picture: .gif (animation), .mp4 (needs ffmpeg) or .png (contact sheet of evenly spaced frames).",
)
@click.option(
    "--compare",
    "others",
    multiple=True,
    type=click.Path(dir_okay=False),
    help="More motions drawn side by side on the same scale (repeat, e.g. --compare blend.bvh --compare b.bvh).",
)
@click.option("--range", "--frames", "frame_range", type=FRAMES, help="Render frames START:END.")
@click.option(
    "--fps",
    type=Number(*FPS_RANGE),
    help=f"Playback rate, {FPS_RANGE[0]:g} to {FPS_RANGE[1]:,.0f} (default the motion's; GIFs above 50 fps show "
    "every k-th frame).",
)
@click.option(
    "--size", type=Size(), default="640x480", show_default=True, help="Pixels of each picture (all panels together)."
)
@strict_option
@force_option
@click.option(
    "--camera",
    type=click.Choice(["auto", "follow", "fixed"]),
    default="auto",
    show_default=True,
    help="follow: move the view along the floor with the body; fixed: one view of the whole motion; auto: follow "
    "when the body travels more than 3 body heights.",
)
@click.option("--no-contacts", is_flag=True, help="Do not mark planted feet.")
@memory_option
def render(source, output, others, frame_range, fps, size, strict, force, camera, no_contacts):
    """Draw SOURCE (and --compare motions) as a stick figure from forward kinematics; planted feet are drawn in
    orange with a mark on the floor."""
    from ..pictures.render import render_motions

    paths = [source, *others]
    refuse_stdin_twice(paths)
    check_outputs([output], paths, force=force)
    motions = [read_motion(path, strict) for path in paths]
    result = render_motions(
        motions,
        output,
        labels=[short(p) for p in paths],
        frame_range=frame_range,
        fps=fps,
        size=size,
        camera=camera,
        contacts=not no_contacts,
    )
    stderr.print(f"wrote {output}: {result.frames} frames at {result.fps:.4g} fps")

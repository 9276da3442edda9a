"""Options several commands share, as decorators: strict reading, --force, --plot, joint maps, --match, Dask,
landmarks, blend's feet and transition options, and the analysis options that become a Metric.
"""

import click

from ..model.joint_presets import PRESETS
from .types import (
    FRAMES,
    MAX_ANALYSIS_RATE,
    MAX_JOBS,
    Integer,
    JointMapOption,
    LibraryChoice,
    Number,
    TransitionWindow,
    output_path,
)

DASK_HELP = "'local': start an embedded local Dask cluster."
JOBS_HELP = f"Local worker processes (or Dask workers with --dask local), at most {MAX_JOBS}."
strict_option = click.option(
    "--strict", is_flag=True, help="Refuse files whose 'Frames:' count disagrees with the rows."
)
force_option = click.option("--force", is_flag=True, help="Allow writing over an input file.")
plot_option = click.option("--plot", "plot_path", type=output_path(), help="Also draw what was computed to this PNG.")


def dask_options(scheduler_help: str):
    """--scheduler ADDRESS (``scheduler_help``: what runs on that cluster) and --dask local; the command reads them
    with :func:`dask_scheduler`."""

    def decorate(function):
        function = click.option("--dask", type=click.Choice(["local"]), help=DASK_HELP)(function)
        return click.option("--scheduler", help=scheduler_help)(function)

    return decorate


def dask_scheduler(scheduler: str | None, dask: str | None) -> str | None:
    """The library's ``scheduler`` from --scheduler and --dask (a usage error when both are given)."""
    if scheduler and dask:
        raise click.UsageError("choose one of --scheduler and --dask")
    return scheduler or dask


def _set_memory_budget(ctx, param, value):
    """--max-memory: this run's budget (also checks MOCAPSHAPE_MAX_MEMORY when the option is not given)."""
    from ..memory import memory_budget, parse_size, set_memory_budget

    if value is None:
        set_memory_budget(None)
        memory_budget()  # a bad environment variable is a usage error before any work
        return
    try:
        set_memory_budget(parse_size(value))
    except ValueError as error:
        raise click.BadParameter(str(error)) from None


memory_option = click.option(
    "--max-memory",
    metavar="SIZE",
    expose_value=False,
    callback=_set_memory_budget,
    help="Memory budget for the large arrays, e.g. 4G (default: $MOCAPSHAPE_MAX_MEMORY, else half the memory "
    "this process may use). Work estimated above it is refused before it starts: exit 2 when an option asked "
    "for that size, 65 when the input did.",
)

map_option = click.option(
    "--map",
    "joint_map",
    type=JointMapOption(),
    metavar="FILE|PRESET|auto",
    help="Rename the second motion's joints into the first's names: a JSON {theirs: ours} or CSV theirs,ours file, "
    f"a preset ({', '.join(PRESETS)}), or 'auto' (the one preset that makes the trees match).",
)
common_joints_option = click.option(
    "--common-joints", is_flag=True, help="Compare on the joints both motions have (the others are named on stderr)."
)


def match_option(default: str, choices: tuple[str, ...]):
    """``--match``: whole motions, or the shorter against its best window of the longer."""
    extra = " 'auto': window where one lasts more than 1.5 times the other, else whole." if "auto" in choices else ""
    return click.option(
        "--match",
        type=click.Choice(list(choices)),
        default=default,
        show_default=True,
        help="'whole': whole motion against whole motion; 'window': the shorter (in seconds) against its best "
        "window of the longer, at least half the shorter's duration." + extra,
    )


def landmarks_option(function):
    """``--landmarks contacts|FILE``."""
    return click.option(
        "--landmarks",
        "landmarks",
        metavar="contacts|FILE",
        help="Pin the warp through frame pairs: 'contacts' (both motions' footstrikes and toe-offs of each foot, "
        "paired in order) or a JSON/CSV file of [first, second] file frames.",
    )(function)


def blend_footplant_options(function):
    """Options of blend for landmarks, footplants, transitions and the report."""
    options = [
        landmarks_option,
        click.option("--no-landmarks", is_flag=True, help="Do not pin the warp through the contacts."),
        click.option("--no-footplants", is_flag=True, help="Plain SRV blend: do not hold planted feet."),
        click.option(
            "--transition",
            type=TransitionWindow(),
            help="Play FIRST, move into SECOND over this window of the blend (START:LENGTH in seconds, or frames "
            "with an f suffix; smoothstep ease), then play SECOND; replaces --weight.",
        ),
        click.option(
            "--weights-curve",
            type=click.Path(dir_okay=False),
            help="Blend fraction over the blend's time: JSON [[seconds, weight], ...] or CSV lines seconds,weight.",
        ),
        click.option("--report", "report_path", type=output_path(), help="Write the blend report (JSON)."),
        click.option("--json", "as_json", is_flag=True, help="Print the blend report as JSON on stdout."),
    ]
    for option in reversed(options):
        function = option(function)
    return function


def rebuilt_geometry_option(verb: str):
    """``--geometry`` of the commands that write new rotations (blend, close): rotations by default."""
    return click.option(
        "--geometry",
        type=LibraryChoice("..model.metric", "GEOMETRIES"),
        default="rotations",
        show_default=True,
        help=f"{verb} joint rotations, or bone directions in the world (rotations rebuilt from them).",
    )


def non_negative(flag: str, default: float, help_text: str, maximum: float | None = None):
    """A finite, non-negative number option (at most ``maximum``) with its default shown."""
    return click.option(
        flag, type=Number(minimum=0, maximum=maximum), default=default, show_default=True, help=help_text
    )


def analysis_options(function):
    """Options shared by the commands that compare motions; they become a Metric."""
    options = [
        click.option(
            "--range",
            "--frames",
            "frames",
            type=FRAMES,
            help="Use frames START:END of every input (1: drops a CMU T-pose).",
        ),
        click.option("--joints", help="Comma-separated joints to compare (default: all)."),
        click.option("--exclude", help="Comma-separated joints to leave out."),
        click.option(
            "--joint-weights",
            type=click.Path(dir_okay=False),
            help="JSON {joint: weight} or lines 'joint,weight' (default weight 1).",
        ),
        click.option(
            "--geometry",
            type=LibraryChoice("..model.metric", "GEOMETRIES"),
            default="directions",
            show_default=True,
            help="Compare bone directions in the world (S^2 per bone, plus the root path) or joint rotations "
            "(SO(3) per joint).",
        ),
        click.option(
            "--heading",
            type=LibraryChoice("..model.metric", "HEADINGS"),
            default="free",
            show_default=True,
            help="free: minimize over a turn of the second motion about the up axis (facing directions differ).",
        ),
        non_negative(
            "--analysis-rate",
            60.0,
            f"Hz, at most {MAX_ANALYSIS_RATE:g}: distances and warps use each motion resampled to this rate "
            "(0: each file's own frames).",
            maximum=MAX_ANALYSIS_RATE,
        ),
        non_negative(
            "--cutoff", 6.0, "Hz: low-pass filter on the group before resampling (-3 dB point; 0: no filter)."
        ),
        non_negative(
            "--translation-weight",
            1.0,
            "Weight of the root path, in body heights (1 body height counts like 1 radian; 0 ignores it).",
        ),
        click.option(
            "--max-step",
            type=Integer(1, 20),
            default=7,
            show_default=True,
            help="Warp steps (a, b) coprime with a, b <= this (7 gives 35 slopes).",
        ),
        click.option("--exact", is_flag=True, help="Always solve the full DP table (no coarse-to-fine)."),
        strict_option,
    ]
    for option in reversed(options):
        function = option(function)
    return function


def metric_from(options: dict, align: bool = True):
    """The Metric of the analysis options."""
    from ..model.metric import Metric, read_joint_weights

    def split(text):
        return tuple(n.strip() for n in text.split(",") if n.strip()) if text else None

    return Metric(
        geometry=options["geometry"],
        heading=options["heading"],
        analysis_rate=options["analysis_rate"],
        cutoff=options["cutoff"],
        translation_weight=options["translation_weight"],
        joint_weights=read_joint_weights(options["joint_weights"]) if options["joint_weights"] else {},
        joints=split(options["joints"]),
        exclude=split(options["exclude"]) or (),
        align=align,
        max_step=options["max_step"],
        coarse_to_fine=not options["exact"],
    )


def landmark_spec(value, default):
    """The library's landmarks for a --landmarks value: 'contacts', the file frames of a landmarks file, or
    ``default`` when not given."""
    if value is None:
        return default
    if value.strip().lower() == "contacts":
        return "contacts"
    from ..feet.landmarks import read_landmarks

    return read_landmarks(value)

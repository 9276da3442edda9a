"""Commands on motion sets: mean (the elastic Karcher mean, every input registered to it, gait cycles and bands) and
modes (principal modes at the mean, written as motions)."""

import re
from pathlib import Path

import click

from ..io.output import atomic_write, check_outputs, json_text
from .common import EXIT_CODES_HELP, Failure, read_motion, short, stderr
from .options import JOBS_HELP, analysis_options, dask_options, dask_scheduler, force_option, map_option, metric_from
from .types import FILE_PATH, MAX_JOBS, Number


def set_options(function):
    """Inputs, the iteration's settings and the backends, shared by mean and modes."""
    options = [
        click.argument("inputs", nargs=-1),
        click.option("--list", "list_file", type=FILE_PATH, help="A file of lines 'path' (or 'path<tab or ,>label')."),
        click.option(
            "--tolerance",
            type=Number(minimum=0),
            default=1e-3,
            show_default=True,
            help="Stop when a step lowers the energy (sum of squared distances to the mean) by less than this share.",
        ),
        click.option(
            "--gradient-tolerance",
            type=Number(minimum=0),
            default=1e-3,
            show_default=True,
            help="Or when the gradient norm |q - q_bar| is below this share of the mean's SRV norm |q|.",
        ),
        click.option(
            "--max-iterations", type=click.IntRange(0, 1000), default=30, show_default=True, help="At most this many."
        ),
        click.option(
            "--keep-last", is_flag=True, help="Without convergence, still write the last iterate (the exit code is 1)."
        ),
        click.option("--no-footplants", is_flag=True, help="Do not hold the planted feet of the result."),
        click.option("-j", "--jobs", type=click.IntRange(1, MAX_JOBS), default=1, show_default=True, help=JOBS_HELP),
        dask_options("Run the registrations on the Dask cluster at this address."),
        force_option,
        map_option,
        analysis_options,
    ]
    for option in reversed(options):
        function = option(function)
    return function


def _entries(inputs, list_file) -> list[str]:
    from ..batch import collect_inputs

    return [entry.path for entry in collect_inputs(inputs, list_file)]


def _mean_of(motions, options, tolerance, gradient_tolerance, max_iterations, keep_last, no_footplants, jobs,
             scheduler, dask, joint_map):  # fmt: skip
    """The library's mean, or with --keep-last the last iterate of one that did not converge (and its message)."""
    from ..errors import NotConvergedError
    from ..statistics.mean import mean

    scheduler = dask_scheduler(scheduler, dask)
    try:
        result = mean(
            motions,
            metric_from(options),
            tolerance=tolerance,
            gradient_tolerance=gradient_tolerance,
            max_iterations=max_iterations,
            footplants=not no_footplants,
            joint_map=joint_map,
            jobs=jobs,
            scheduler=scheduler,
        )
    except NotConvergedError as error:
        if not keep_last:
            raise Failure(f"{error}; nothing was written (--keep-last writes the last iterate)", 1) from None
        stderr.print(f"warning: {error}; writing it (--keep-last)")
        return error.result, str(error)
    return result, None


def _summary(result) -> str:
    history, count = result.history, len(result.inputs)
    return (
        f"mean of {count} motion{'s' if count > 1 else ''} from {short(result.names[result.start])}: "
        f"{result.motion.frame_count} frames at {result.motion.fps:.6g} fps; energy {history[0]['energy']:.5g} -> "
        f"{result.energy:.5g} in {result.iterations} iterations ({result.reason}), "
        f"{result.settings.get('seconds', 0.0):.2f} s"
    )


def _aligned_names(names: list[str]) -> list[str]:
    """A file name per input for --aligned: its stem, numbered where two inputs share one."""
    stems = [re.sub(r"[^\w.+-]", "_", short(n)) for n in names]
    return [f"{s}.bvh" if stems.count(s) == 1 else f"{k:03d}_{s}.bvh" for k, s in enumerate(stems)]


@click.command("mean", epilog=EXIT_CODES_HELP)
@set_options
@click.option("-o", "--output", help="The mean motion as BVH ('-' for stdout).")
@click.option("--report", "report_path", type=FILE_PATH, help="Write the report (iterations, registrations) as JSON.")
@click.option("--aligned", "aligned_dir", type=click.Path(file_okay=False), help="Write each input retimed onto the "
              "mean's frames into this folder.")  # fmt: skip
@click.option("--cycles", "cycles_file", type=FILE_PATH, help="Cut this take into gait cycles (footstrike to the next "
              "footstrike of one foot) and average them, instead of INPUTS.")  # fmt: skip
@click.option("--side", help="With --cycles: the foot whose footstrikes cut the cycles (default: most strikes).")
@click.option("--plot", "plot_path", type=FILE_PATH, help="Draw hip, knee and ankle flexion over 0-100% of the "
              "cycle (mean +- 1 SD, elastic beside plain time normalization) to this PNG.")  # fmt: skip
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON on stdout.")
def mean_command(inputs, list_file, output, report_path, aligned_dir, cycles_file, side, plot_path, as_json, tolerance,
                 gradient_tolerance, max_iterations, keep_last, no_footplants, jobs, scheduler, dask, force, joint_map,
                 **options):  # fmt: skip
    """The elastic (Karcher) mean of INPUTS (BVH files, folders, globs) on the shape space, every input registered
    to it (time warp and heading).

    From the medoid it registers every motion to the current mean, averages the registered SRVs and maps back by
    R^-1 from the mean start pose, until the energy (the sum of squared distances to the mean) stops falling. The
    mean is written in the first input's skeleton, facing and starting as it does, with its planted feet held.
    """
    from ..io.bvh import write_bvh

    if as_json and output == "-":
        raise click.UsageError("--json and -o - would both use stdout")
    if not (output or report_path or aligned_dir or plot_path or as_json):
        raise click.UsageError("nothing to write: give -o, --report, --aligned, --plot or --json")
    if cycles_file:
        if inputs or list_file:
            raise click.UsageError("--cycles averages the cycles of one take: give no other inputs")
        sources = [cycles_file]
    else:
        sources = _entries(inputs, list_file)
        if not sources:
            raise click.UsageError("mean needs at least one motion")
        if side:
            raise click.UsageError("--side picks the foot of --cycles")
    check_outputs([output, report_path, plot_path], sources + [list_file, options["joint_weights"]], force=force)
    if aligned_dir and Path(aligned_dir).exists() and not Path(aligned_dir).is_dir():
        raise click.UsageError(f"--aligned {aligned_dir}: is not a folder")
    if cycles_file:
        from ..statistics.cycles import gait_cycles, striking_side

        take = read_motion(cycles_file, options["strict"], options["frames"])
        side = striking_side(take, side)
        motions = gait_cycles(take, side=side)
        stderr.print(f"{cycles_file}: {len(motions)} gait cycles of the {side} foot")
    else:
        motions = [read_motion(path, options["strict"], options["frames"]) for path in sources]
    result, failure = _mean_of(motions, options, tolerance, gradient_tolerance, max_iterations, keep_last,
                               no_footplants, jobs, scheduler, dask, joint_map)  # fmt: skip
    report = result.to_dict()
    if plot_path:  # before any output is written: a skeleton without legs has no bands
        from ..statistics.cycles import gait_bands

        report["bands"] = gait_bands(result, side=side)
    if output:
        write_bvh(result.motion, output)
    if plot_path:
        from ..pictures.plots import plot_bands

        plot_bands(report["bands"], plot_path)
    if aligned_dir:
        folder = Path(aligned_dir)
        folder.mkdir(parents=True, exist_ok=True)
        names = _aligned_names(list(result.names))
        check_outputs([folder / name for name in names], sources, force=force)
        for k, name in enumerate(names):
            write_bvh(result.aligned(k), folder / name)
        report["aligned"] = [str(folder / name) for name in names]
    if report_path:
        atomic_write(report_path, json_text(report))
    if as_json:
        click.echo(json_text(report), nl=False)
    stderr.print(_summary(result) + (f"; wrote {output}" if output and output != "-" else ""))
    if failure:
        raise Failure(failure, 1)


@click.command("modes", epilog=EXIT_CODES_HELP)
@set_options
@click.option("-o", "--output", "folder", required=True, type=click.Path(file_okay=False), help="Folder to write the "
              "mean and each mode's motions into (created if missing).")  # fmt: skip
@click.option("-k", "--components", type=click.IntRange(1, 1000), default=3, show_default=True, help="Modes to write.")
@click.option("--report", "report_path", type=FILE_PATH, help="Also write the modes' report (JSON) here.")
@click.option("--json", "as_json", is_flag=True, help="Print the modes' report as JSON on stdout.")
def modes_command(inputs, list_file, folder, components, report_path, as_json, tolerance, gradient_tolerance,
                  max_iterations, keep_last, no_footplants, jobs, scheduler, dask, force, joint_map,
                  **options):  # fmt: skip
    """Principal modes of INPUTS: tangent PCA of the registered SRVs at their elastic mean.

    Writes FOLDER/mean.bvh, and for each of the first --components modes the motions at -2, -1, +1 and +2 standard
    deviations along it (FOLDER/mode1_-2sd.bvh, ...), and FOLDER/modes.json: explained variance and every input's
    scores.
    """
    from ..io.bvh import write_bvh
    from ..statistics.modes import modes

    sources = _entries(inputs, list_file)
    if len(sources) < 2:
        raise click.UsageError("modes needs at least two motions")
    target = Path(folder)
    if target.exists() and not target.is_dir():
        raise click.UsageError(f"-o {folder}: is not a folder")
    check_outputs([report_path], sources + [list_file, options["joint_weights"]], force=force)
    motions = [read_motion(path, options["strict"], options["frames"]) for path in sources]
    result, failure = _mean_of(motions, options, tolerance, gradient_tolerance, max_iterations, keep_last,
                               no_footplants, jobs, scheduler, dask, joint_map)  # fmt: skip
    model = modes(result, components=components)
    target.mkdir(parents=True, exist_ok=True)
    written = {"mean": str(target / "mean.bvh")}
    for k in range(model.components):
        for deviations in (-2, -1, 1, 2):
            written[f"mode{k + 1}_{deviations:+d}sd"] = str(target / f"mode{k + 1}_{deviations:+d}sd.bvh")
    check_outputs(list(written.values()) + [target / "modes.json"], sources, force=force)
    write_bvh(result.motion, written["mean"])
    for k in range(model.components):
        for deviations in (-2, -1, 1, 2):
            motion = model.along(k, deviations, footplants=not no_footplants)
            write_bvh(motion, written[f"mode{k + 1}_{deviations:+d}sd"])
    report = {"mean": result.to_dict(), "modes": model.to_dict(), "written": written}
    atomic_write(target / "modes.json", json_text(report))
    if report_path:
        atomic_write(report_path, json_text(report))
    if as_json:
        click.echo(json_text(report), nl=False)
    else:
        for k, (share, sigma) in enumerate(zip(model.explained, model.sigmas)):
            click.echo(f"mode {k + 1}: {100 * share:.1f}% of the variance (cumulative "
                       f"{100 * sum(model.explained[: k + 1]):.1f}%), SD {sigma:.4g}")  # fmt: skip
    stderr.print(_summary(result) + f"; wrote {len(written)} motions into {folder}")
    if failure:
        raise Failure(failure, 1)

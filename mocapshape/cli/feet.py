"""The contacts command: each foot's contact intervals, footstrikes and toe-offs, as text, JSON, CSV or a plot."""

import click

from ..io.output import atomic_write, check_outputs, json_text
from .common import EXIT_CODES_HELP, PLOT, TABLE, check_kinds, read_motion
from .options import force_option, plot_option, strict_option
from .types import FRAMES


@click.command(name="contacts", epilog=EXIT_CODES_HELP)
@click.argument("source", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print the contacts as JSON.")
@click.option("--csv", "as_csv", is_flag=True, help="Print one row per frame: 1/0 contact of each foot, airborne.")
@click.option("-o", "--output", help="Write the JSON or CSV here instead of stdout.")
@click.option("--range", "--frames", "frame_range", type=FRAMES, help="Use frames START:END (1: drops a T-pose).")
@strict_option
@force_option
@plot_option
def contacts_command(source, as_json, as_csv, output, frame_range, strict, force, plot_path):
    """Foot contacts of SOURCE: intervals, footstrikes, toe-offs and the floor, per foot.

    Frames are 0-based file frames; intervals are START:STOP with STOP exclusive. The rule (heights and speeds in
    body heights, hysteresis, minimum duration) is described in the README.
    """
    from ..feet.contacts import detect_contacts

    if as_json and as_csv:
        raise click.UsageError("choose one of --json and --csv")
    check_kinds((output, TABLE, "the contacts"), (plot_path, PLOT, "the plot"))
    check_outputs([output, plot_path], [source], force=force)
    found = detect_contacts(read_motion(source, strict, frame_range))
    first = found.first_frame
    if plot_path:
        from ..pictures.plots import plot_contacts

        plot_contacts(found, plot_path, first_frame=first)
    if output and not (as_json or as_csv):
        as_csv = output.lower().endswith(".csv")
        as_json = not as_csv
    if as_json or as_csv:
        text = found.to_csv() if as_csv else json_text(found.to_dict())
        atomic_write(output or "-", text)
        return
    report = found.to_dict()
    click.echo(
        f"{source}: floor at {report['floor']:.6g} ({'XYZ'[found.up]} up), body height {report['body_height']:.6g}, "
        f"{report['frames']} frames from file frame {first}"
    )
    for foot in report["feet"]:
        spans = ", ".join(f"{a}:{b}" for a, b in foot["intervals"]) or "none"
        click.echo(
            f"  {foot['side']} ({foot['joints']['ankle']}): in contact {100 * foot['contact_fraction']:.0f} % of the "
            f"frames; contacts {spans}; footstrikes {foot['footstrikes']}; toe-offs {foot['toe_offs']}"
        )
    click.echo("  airborne: " + (", ".join(f"{a}:{b}" for a, b in report["airborne"]) or "never"))

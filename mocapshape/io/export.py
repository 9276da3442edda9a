"""Export world joint positions (forward kinematics) as CSV, NPZ or JSON, and summarize a motion for ``info``.

Positions are in the file's length unit and world frame; points are the joints in file order, then End Sites.

Public functions: export_positions, describe, EXPORT_SUFFIXES.
"""

import io
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import ArgumentError

if TYPE_CHECKING:  # the command line reads EXPORT_SUFFIXES without loading the maths (numpy: in the functions)
    from ..model.motion import Motion
from .output import atomic_write, json_text

EXPORT_SUFFIXES = (".csv", ".npz", ".json")


def export_positions(motion: "Motion", path: str | Path) -> None:
    """Write world positions of every joint and End Site, per frame, in the format named by ``path``'s suffix."""
    import numpy as np

    suffix = Path(str(path)).suffix.lower()
    positions = motion.world_positions()
    names = motion.skeleton.point_names
    times = np.arange(motion.frame_count) * motion.frame_time
    if suffix == ".csv":
        header = ["frame", "time"] + [f"{name}.{axis}" for name in names for axis in "xyz"]
        table = np.column_stack([np.arange(motion.frame_count), times, positions.reshape(motion.frame_count, -1)])
        text = io.StringIO()
        text.write(",".join(_csv_field(h) for h in header) + "\n")
        np.savetxt(text, table, delimiter=",", fmt=["%d"] + ["%.17g"] * (table.shape[1] - 1))
        atomic_write(path, text.getvalue())
    elif suffix == ".npz":
        binary = io.BytesIO()
        np.savez(binary, positions=positions, point_names=np.array(names), frame_time=motion.frame_time)
        atomic_write(path, binary.getvalue())
    elif suffix == ".json":
        document = {
            "frame_time": motion.frame_time,
            "frames": motion.frame_count,
            "points": list(names),
            "units": "file length unit, world frame",
            "positions": positions.tolist(),
        }
        atomic_write(path, json_text(document, indent=None))
    else:
        raise ArgumentError(f"unknown export format {suffix!r}; use one of {', '.join(EXPORT_SUFFIXES)}")


def _csv_field(text: str) -> str:
    return '"' + text.replace('"', '""') + '"' if any(c in text for c in ',"\n') else text


def describe(motion: "Motion", warnings: list[str]) -> dict:
    """A JSON-ready summary: skeleton (joints, parents, channels, orders), frames, timing, warnings."""
    import numpy as np

    skeleton = motion.skeleton
    joints = [
        {
            "name": name,
            "parent": skeleton.joint_names[parent] if parent >= 0 else None,
            "channels": list(skeleton.channels[j]),
            "rotation_order": skeleton.rotation_order(j) or None,
            "offset": skeleton.offsets[j].tolist(),
        }
        for j, (name, parent) in enumerate(zip(skeleton.joint_names, skeleton.parents))
    ]
    orders = sorted({j["rotation_order"] for j in joints if j["rotation_order"]})
    return {
        "file": motion.source,
        "joints": skeleton.joint_count,
        "end_sites": len(skeleton.end_sites),
        "roots": [skeleton.joint_names[j] for j in np.flatnonzero(skeleton.parents < 0)],
        "channels": skeleton.channel_count,
        "rotation_orders": orders,
        "frames": motion.frame_count,
        "frame_time": motion.frame_time,
        "fps": motion.fps,
        "duration": motion.duration,
        "warnings": list(warnings),
        "skeleton": joints,
    }

"""Footplants of a motion made from one source motion through a time map: a loop (frame for frame) or a retimed
motion (the optimal warp's frames), each foot held over the source's own plants, lifts and steps.

Public names: source_footplants.
"""

import numpy as np

from ..errors import MotionDataError
from ..model.motion import Motion
from .contacts import detect_contacts
from .correction import Footplants
from .footplant import enforce_footplants
from .release import input_bounds
from .targets import carried_target


def source_footplants(
    output: Motion,
    source: Motion,
    frames: np.ndarray,
    *,
    pitch: bool = True,
    target_weight: np.ndarray | None = None,
    free_ends: bool = False,
) -> Footplants | None:
    """Footplants on ``output``, whose frame k shows ``source`` at its (fractional) frame ``frames[k]``: the
    source's plants at the nearest frames (where the map passes over unplanted source frames between two output
    frames, the later one is left unplanted, so a jump from one plant to the next keeps a gap),
    its lifts (and with ``pitch`` its foot pitches) interpolated, its planted-foot steps as targets, and each knee
    bounded by the source's own at the frame shown. ``target_weight`` and ``free_ends`` are
    :func:`~mocapshape.feet.footplant.enforce_footplants`'s. None when the skeleton has no feet."""
    try:
        found = detect_contacts(source)
    except MotionDataError:
        return None
    frames = np.asarray(frames, dtype=float)
    nearest = np.clip(np.rint(frames).astype(np.int64), 0, source.frame_count - 1)
    own = np.arange(source.frame_count)
    plants = []
    low, high = np.minimum(nearest[:-1], nearest[1:]), np.maximum(nearest[:-1], nearest[1:])
    for foot in found.feet:
        shown = foot.planted[nearest]
        lifted = np.concatenate([[0], np.cumsum(~foot.planted)])  # unplanted source frames before each frame
        shown[1:] &= lifted[high] - lifted[np.minimum(low + 1, high)] == 0
        plants.append(shown)
    return enforce_footplants(
        output,
        plants,
        floor=found.floor,
        clearances=[foot.clearance for foot in found.feet],
        lift=[np.interp(frames, own, foot.lift) for foot in found.feet],
        pitch=[np.interp(frames, own, foot.pitch) for foot in found.feet] if pitch else None,
        target_weight=target_weight,
        legs=found.legs,
        free_ends=free_ends,
        targets=[carried_target(source, foot, frames, output.frame_time) for foot in found.feet],
        bounds=input_bounds((source,), found.legs, (found.floor,), frames=frames),
    )

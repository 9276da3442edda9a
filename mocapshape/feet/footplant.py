"""Footplant enforcement: hold planted feet still and on the floor by analytic two-bone IK (docs/METHOD.md section 9).

Given, for each leg (:func:`~mocapshape.feet.contacts.find_legs`), the frames it is planted, :func:`enforce_footplants`
moves each foot rigidly (its world orientation kept) by a correction found per plant, then turns hip, knee and ankle
so that the ankle lands where the corrected foot is:

- *horizontally*, the foot's *pivot* (its point nearest its ground level, so the heel, then the toe as the foot
  rolls) is held still: the correction undoes the pivot's own frame-to-frame motion over the plant, and it is
  centred, so the foot stays where the motion puts it on average over the plant;
- *vertically*, at every frame, the pivot is put at a given height above its ground level (``lift``; blends pass
  their inputs' interpolated lift, so a foot that floats or sinks comes back to where its inputs had it, and heel
  strike, toe-off and the swing keep their inputs' heights), with ``plant_lift`` over a plant (blends pass the
  lower of their inputs' lifts; the two fade into each other over the ramps); without ``lift`` heights are left
  alone;
- *pitch*: with ``pitch``, over the plants (and their ramps) the foot is first turned (about a horizontal axis,
  its heading kept) so that it slopes from ankle to toe as given (blends pass their inputs' interpolated pitch: a
  blend of joint rotations can tilt a planted foot by tens of degrees, as its integrated rotations drift); a
  swinging foot keeps its pitch, which may be near vertical, where a heading is not defined;
- *ramps*: outside a plant the correction fades out (smoothstep) over ``ramp`` seconds, or over half the gap to the
  next plant when that is shorter, so the foot moves continuously; ``strength`` (frames,) in [0, 1] scales every
  correction (a transition corrects only where the blend differs from its inputs);
- *floor*: wherever the corrected foot's lowest point would be below the floor, the foot is raised to it, at every
  frame (no foot below the floor);
- *reach*: where a target is farther from the hip than ``REACH`` of the leg's length, the body is lowered (the joint
  carrying it, e.g. the hips, moves down along the up axis), by the least amount that lets both legs reach,
  smoothed over time (never less than needed); a target still out of reach gets a fully extended leg pointing at it.

IK (:func:`~mocapshape.feet.ik.two_bone_ik`) then turns hip, knee and ankle so the ankle lands on its target. Only local
rotations of hip, knee and ankle and the carrier's position channels change: offsets, hence bone lengths, are
untouched, and frames without a correction keep their channel values bit for bit. Vectorized over frames; the loops
run over the two legs and the joints of the FK.

The parts: the IK (:mod:`.ik`), what a correction follows (:mod:`.targets`), one pass of the correction and its
result :class:`~mocapshape.feet.correction.Footplants` (:mod:`.correction`), and what the inputs show and the release
of harmful plants (:mod:`.release`).

Public names: enforce_footplants, RAMP_SECONDS.
"""

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..model.motion import Motion
from .contacts import Leg, find_legs
from .correction import Footplants, _enforce_once
from .release import Bounds, _released_where_harmful
from .targets import FootTarget

RAMP_SECONDS = 0.2  # fade-out of a correction after a plant, and fade-in before one


def enforce_footplants(
    motion: Motion,
    plants: Sequence[np.ndarray],
    *,
    floor: float | np.ndarray,
    clearances: Sequence[np.ndarray],
    lift: Sequence[np.ndarray] | None = None,
    pitch: Sequence[np.ndarray] | None = None,
    target_weight: np.ndarray | None = None,
    plant_lift: Sequence[np.ndarray] | None = None,
    strength: np.ndarray | None = None,
    legs: tuple[Leg, ...] | None = None,
    ramp: float = RAMP_SECONDS,
    free_ends: bool = False,
    targets: Sequence[FootTarget] | None = None,
    bounds: "Bounds | None" = None,
) -> Footplants:
    """Hold each leg's foot over its plants (see the module docstring), releasing the plants that would harm.

    Parameters are those of the single pass (below) and ``bounds``: what the inputs show
    (:func:`~mocapshape.feet.release.input_bounds`).
    With ``bounds``, the body is never lowered below the inputs' lowest carrier (a target then out of reach gets a
    leg stretched towards it), and every plant whose correction bends a knee farther outside the inputs' flexion
    range (plus ``FLEXION_MARGIN_DEGREES``) than the uncorrected motion is released (its horizontal hold first, then
    its whole correction, ramped out) and listed in :attr:`Footplants.released`. Then, where the feet's sliding
    (share of contact frames), penetration (max, 95th percentile) or contact time (outside the inputs' range and
    farther from their weighted one) is worse than uncorrected, the plants around which a foot slides more or sinks
    deeper are released, then each leg whose own sliding or penetration is worse; if the motion is still worse it is
    returned uncorrected. So the result is never worse than ``motion`` by those measures
    (:mod:`mocapshape.feet.footskate`).

    Single pass:

    Parameters
    ----------
    motion : Motion
    plants : sequence of ndarray of bool, shape (frames,)
        Per leg (in the order of ``legs``), the frames the foot is planted.
    floor : float or ndarray, shape (frames,)
        Floor height, file units along the up axis.
    clearances : sequence of ndarray, shape (foot points,)
        Per leg, each foot point's ground level above the floor, body heights
        (:attr:`~mocapshape.feet.contacts.FootContacts.clearance`).
    lift : sequence of ndarray, shape (frames,), optional
        Per leg, the wanted height of the pivot above its ground level at every frame, body heights (default: as
        it is).
    pitch : sequence of ndarray, shape (frames,), optional
        Per leg, the wanted elevation of the foot (ankle to toe) above the horizontal over the plants, radians
        (default: as it is).
    target_weight : ndarray, shape (frames,), optional
        How much of the ``lift`` and ``pitch`` targets to apply per frame, in [0, 1] (default 1; a loop passes 0
        near its seam, where the input's targets no longer describe the loop).
    plant_lift : sequence of ndarray, shape (frames,), optional
        Per leg, the pivot's height over a plant in place of ``lift`` (fading over the ramps), body heights: a
        blend's interpolated lift can leave a plant in the air where one input is still on the ground and the
        other already lifting, so blends pass the lower of their inputs' lifts (for a motion blended with itself,
        its own).
    strength : ndarray, shape (frames,), optional
        Scale of the corrections in [0, 1] per frame (default 1).
    legs : tuple of Leg, optional
        Default :func:`~mocapshape.feet.contacts.find_legs`.
    ramp : float
        Seconds over which a correction fades in and out around a plant.
    free_ends : bool
        Fade the horizontal hold to 0 at the clip's first and last frames (a loop, whose plants may run across the
        seam: with periodic ``lift`` and ``pitch`` targets every other correction is periodic too).
    targets : sequence of FootTarget, optional
        Per leg, the inputs' own foot motion carried through the time map and the weights
        (:func:`~mocapshape.feet.targets.carried_target`, :meth:`FootTarget.mixed`). Over a plant the pivot then
        steps horizontally as the same point of the inputs' feet does, so a
        foot that drifts in its input drifts the same and only the slide the operation added is removed (a motion
        blended with itself gets no correction); and no foot is raised above the floor where its inputs' foot is
        as deep. Default: held still, and every foot above the floor.
    bounds : Bounds, optional
        What the inputs show (see above); default no releases.
    """
    legs = legs or find_legs(motion)
    settings: dict[str, Any] = {
        "floor": floor,
        "clearances": clearances,
        "lift": lift,
        "pitch": pitch,
        "target_weight": target_weight,
        "plant_lift": plant_lift,
        "strength": strength,
        "legs": legs,
        "ramp": ramp,
        "free_ends": free_ends,
        "targets": targets,
        "lowest_carrier": None if bounds is None else bounds.lowest_carrier,
    }
    result = _enforce_once(motion, plants, **settings)
    if bounds is None or not any(result.corrected_frames.values()):
        return result
    return _released_where_harmful(motion, [np.asarray(p, bool) for p in plants], result, bounds, settings)

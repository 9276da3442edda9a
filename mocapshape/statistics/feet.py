"""Footplants of a mean: the planted feet of every registered input, carried through its warp and averaged.

As a blend does for two inputs (:mod:`mocapshape.operations.blend_feet`), for n: a foot of the mean is planted where
the mean of the inputs' signed times to their own plant boundaries (seconds, positive inside a plant, each on its
own clock at the frame its warp shows) is positive, that is where most inputs, weighted by how deep into or out of a
plant they are, have it planted. Its lift and pitch are the inputs' means (over a plant the least of their lifts,
as a blend takes the lower of two), its clearances and floor the inputs' means, and the bounds of
:func:`~mocapshape.feet.footplant.enforce_footplants` (knee flexion, the lowest body, contact time) span all
inputs, so the correction never makes the feet worse than uncorrected.

Public names: mean_footplants.
"""

from collections.abc import Sequence

import numpy as np

from ..errors import MotionDataError
from ..feet.contacts import Contacts, detect_contacts
from ..feet.correction import Footplants
from ..feet.footplant import enforce_footplants
from ..feet.footskate import foot_frames
from ..feet.release import FLEXION_MARGIN_DEGREES, Bounds, knee_flexion
from ..feet.targets import signed_seconds
from ..model.configuration import body_root
from ..model.motion import Motion


def _contacts(motions: Sequence[Motion]) -> list[Contacts] | None:
    try:
        return [detect_contacts(m) for m in motions]
    except MotionDataError:  # no two feet in the tree
        return None


def mean_footplants(mean: Motion, inputs: Sequence[Motion], frames: Sequence[np.ndarray]) -> Footplants | None:
    """Footplants of ``mean`` from its inputs (each in the mean's joint layout), input i shown at its fractional
    ``frames[i]`` (mean frames,) at each frame of the mean; None where the skeleton has no feet or the inputs'
    legs differ."""
    found = _contacts(inputs)
    if found is None:
        return None
    legs = found[0].legs
    plants, lifts, plant_lifts, pitches, clearances = [], [], [], [], []
    for leg in legs:
        feet = [next((f for f in c.feet if f.leg.ankle == leg.ankle), None) for c in found]
        if any(foot is None for foot in feet):
            return None
        signed, lift, pitch = [], [], []
        for foot, motion, shown in zip(feet, inputs, frames):
            assert foot is not None
            own = np.arange(motion.frame_count)
            signed.append(np.interp(shown, own, signed_seconds(foot.planted, motion.frame_time)))
            lift.append(np.interp(shown, own, foot.lift))
            pitch.append(np.interp(shown, own, foot.pitch))
        plants.append(np.mean(signed, axis=0) > 0)
        lifts.append(np.mean(lift, axis=0))
        plant_lifts.append(np.min(lift, axis=0))
        pitches.append(np.mean(pitch, axis=0))
        clearances.append(np.mean([foot.clearance for foot in feet if foot is not None], axis=0))
    floors = [c.floor for c in found]
    margin = np.radians(FLEXION_MARGIN_DEGREES)
    flexion = np.concatenate([knee_flexion(m, legs) for m in inputs])
    carrier, up = body_root(inputs[0])[-1], inputs[0].up_axis()
    contact = [float(foot_frames(m, floor, legs)[0].mean()) for m, floor in zip(inputs, floors)]
    bounds = Bounds(
        np.stack([flexion.min(axis=0) - margin, flexion.max(axis=0) + margin], axis=-1),
        min(float(m.world_transforms()[0][:, carrier, up].min()) for m in inputs),
        float(np.mean(contact)),
        (min(contact), max(contact)),
    )
    return enforce_footplants(
        mean,
        plants,
        floor=float(np.mean(floors)),
        clearances=clearances,
        lift=lifts,
        plant_lift=plant_lifts,
        pitch=pitches,
        legs=legs,
        bounds=bounds,
    )

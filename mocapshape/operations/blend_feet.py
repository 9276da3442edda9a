"""Footplants of a blend: the planted feet of both inputs, carried through the warp and the weights.

A foot is planted where the fraction-weighted mean of both inputs' signed times to their own plant boundaries
(each on its own clock, along the warp) is positive; its lift, pitch, clearance and target steps are both inputs'
interpolated, and corrections act only where the fraction is strictly between 0 and 1
(:mod:`mocapshape.feet.footplant` does the enforcing).

Public names: blend_footplants.
"""

import numpy as np

from ..easing import smoothstep
from ..feet.correction import Footplants
from ..feet.footplant import RAMP_SECONDS, enforce_footplants
from ..feet.release import input_bounds
from ..feet.targets import carried_target, signed_seconds
from ..model.motion import Motion
from .blend_plan import BlendPlan


def blend_footplants(
    plan: BlendPlan,
    motion: Motion,
    nodes: np.ndarray,
    position: np.ndarray,
    theta: np.ndarray,
    phi: np.ndarray,
    fraction: np.ndarray,
    floor: np.ndarray,
) -> Footplants | None:
    """Footplants of a blend from both inputs' plants (each input's signed time to its plant boundaries, on its own
    clock, interpolated by the fraction along the warp), lifts and clearances; corrections only where the fraction
    is strictly between 0 and 1."""
    contacts_a, contacts_b = plan.contacts
    assert contacts_a is not None and contacts_b is not None
    motion_a, motion_b = plan.first.motion, plan.second.motion
    frames_a, frames_b = motion_a.frame_count, motion_b.frame_count
    node_index = np.arange(len(plan.theta), dtype=float)
    plants, lifts, plant_lifts, pitches, clearances = [], [], [], [], []
    weight = float(np.mean(fraction))
    partners = [next((f for f in contacts_b.feet if f.leg.ankle == foot.leg.ankle), None) for foot in contacts_a.feet]
    if any(partner is None for partner in partners):  # the legs found differ (extreme poses): nothing to pair
        return None
    for foot_a, foot_b in zip(contacts_a.feet, partners):
        assert foot_b is not None
        seconds_a = np.interp(
            plan.theta * (frames_a - 1), np.arange(frames_a), signed_seconds(foot_a.planted, motion_a.frame_time)
        )
        seconds_b = np.interp(
            plan.phi * (frames_b - 1), np.arange(frames_b), signed_seconds(foot_b.planted, motion_b.frame_time)
        )
        mixed = (1 - nodes) * seconds_a + nodes * seconds_b
        shown = np.interp(position, node_index, mixed) > 0
        # a gap between two plants that falls between two frames of the blend (where the warp runs fast) is kept
        lifted = np.concatenate([[0], np.cumsum(mixed <= 0)])
        low = np.floor(position[:-1]).astype(np.int64) + 1  # nodes strictly between consecutive frames
        high = np.maximum(np.ceil(position[1:]).astype(np.int64), low)
        shown[1:] &= lifted[np.minimum(high, len(mixed))] - lifted[np.minimum(low, len(mixed))] == 0
        plants.append(shown)
        lift_a = np.interp(theta, np.arange(frames_a), foot_a.lift)
        lift_b = np.interp(phi, np.arange(frames_b), foot_b.lift)
        lifts.append((1 - fraction) * lift_a + fraction * lift_b)
        plant_lifts.append(np.minimum(lift_a, lift_b))
        pitch_a = np.interp(theta, np.arange(frames_a), foot_a.pitch)
        pitch_b = np.interp(phi, np.arange(frames_b), foot_b.pitch)
        pitches.append((1 - fraction) * pitch_a + fraction * pitch_b)
        clearances.append((1 - weight) * foot_a.clearance + weight * foot_b.clearance)
    blending = (fraction > 0) & (fraction < 1)
    if not np.any(blending):
        return None
    # where the fraction reaches 0 or 1 (a transition's ends) the corrections fade in over half the blending
    # stretch (at least RAMP_SECONDS), so they grow no faster than the blend departs from its inputs
    index = np.arange(len(blending))
    outside = np.flatnonzero(~blending)
    ramp = max(round(RAMP_SECONDS / motion.frame_time), int(blending.sum()) // 2, 1)
    if len(outside):
        k = np.clip(np.searchsorted(outside, index), 0, len(outside) - 1)
        distance = np.minimum(np.abs(index - outside[k]), np.abs(index - outside[np.maximum(k - 1, 0)]))
        strength = np.where(blending, smoothstep(distance / ramp), 0.0)
    else:
        strength = np.ones(len(blending))
    # the target follows both inputs' own feet through the warp and the weights, so only added slide is removed
    targets = [
        carried_target(motion_a, foot_a, theta, motion.frame_time).mixed(
            carried_target(motion_b, foot_b, phi, motion.frame_time), fraction
        )
        for foot_a, foot_b in zip(contacts_a.feet, partners)
        if foot_b is not None
    ]
    legs = contacts_a.legs
    return enforce_footplants(
        motion,
        plants,
        floor=floor,
        clearances=clearances,
        lift=lifts,
        plant_lift=plant_lifts,
        pitch=pitches,
        strength=strength,
        legs=legs,
        targets=targets,
        bounds=input_bounds((motion_a, motion_b), legs, (contacts_a.floor, contacts_b.floor), weight),
    )

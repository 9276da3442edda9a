"""Clips one after another: :func:`concatenate`, the root carried along the floor, seams cut or played as elastic
transitions (:class:`~mocapshape.operations.blending.Transition`).

Public names: concatenate, concatenate_with_seams, Concatenation.
"""

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..errors import ArgumentError, MotionDataError, located
from ..model.correspondence import in_layout, match_joints, reordered, same_layout
from ..model.editing import resample
from ..model.motion import Motion
from ..model.skeleton import POSITION_CHANNELS
from .blend_plan import BLEND_METRIC, plan_blend
from .blend_results import blend_pose_report
from .blending import blend_with_plan
from .comparison import JointMap, corresponding
from .transitions import Transition


def _root_shifted(motion: Motion, root: int, shift: np.ndarray) -> Motion:
    """The motion with ``shift`` (3,) added to the root's position channels (other values untouched)."""
    values = motion.channel_values.copy()
    start = motion.skeleton.channel_starts[root]
    for k, channel in enumerate(motion.skeleton.channels[root]):
        if channel in POSITION_CHANNELS:
            values[:, start + k] += shift[POSITION_CHANNELS.index(channel)]
    return replace(motion, channel_values=values)


def concatenate(
    motions: Sequence[Motion], *, root: str = "continue", interpolation: str = "cubic", transition: float = 0.0
) -> Motion:
    """The clips one after another (see :func:`concatenate_with_seams`, which also reports each seam)."""
    return concatenate_with_seams(motions, root=root, interpolation=interpolation, transition=transition).motion


@dataclass(frozen=True)
class Concatenation:
    """The joined motion (:func:`concatenate_with_seams`) and, per seam played as a transition, its report: the
    output frames it spans, what footplant enforcement did and the pose change against both clips' frames
    (:func:`~mocapshape.operations.blending.blend_pose_report`)."""

    motion: Motion
    seams: tuple[dict[str, Any], ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: frames, frame time and the seams."""
        return {
            "frames": self.motion.frame_count,
            "frame_time": self.motion.frame_time,
            "seams": list(self.seams),
        }

    def __repr__(self) -> str:
        return f"Concatenation({self.motion.frame_count} frames at {self.motion.fps:.6g} fps, {len(self.seams)} seams)"


def concatenate_with_seams(
    motions: Sequence[Motion],
    *,
    root: str = "continue",
    interpolation: str = "cubic",
    transition: float = 0.0,
    joint_map: JointMap = None,
) -> Concatenation:
    """The clips one after another, in the first one's skeleton and frame rate.

    Joints correspond by name and parent (:mod:`mocapshape.model.correspondence`; a clip of another layout is read
    through it, a clip of another frame rate is resampled to the first's). ``root="continue"`` moves each clip along
    the floor so its root starts one step (the previous clip's last root step) past where the previous clip ends;
    ``"keep"`` leaves every root where it was captured. ``joint_map`` renames the later clips' joints into the first's
    (as :func:`mocapshape.distance`'s).

    ``transition`` (seconds T, 0 for a cut) overlaps each clip's first 2 T seconds with the previous clip's last
    2 T and plays the overlap as the elastic transition of the two (:class:`~mocapshape.operations.blending.Transition`
    on
    the SRV geodesic, time-aligned, joint rotations, fixed heading, the default landmarks and footplants): over its
    first T the weight eases from 0 to 1, then the next clip plays on its own timing, so the seam begins as the
    previous clip's frame and ends as the next clip's exactly. With ``root="continue"`` the next clip is moved to
    start where the overlap starts. The result is shorter by about the overlaps.
    """
    if not motions:
        raise ArgumentError("nothing to concatenate")
    if root not in ("continue", "keep"):
        raise ArgumentError(f"root must be 'continue' or 'keep', got {root!r}")
    if not (np.isfinite(transition) and transition >= 0):
        raise ArgumentError(f"a transition must be a number of seconds >= 0, got {transition!r}")
    first = motions[0]
    motions = [first] + [corresponding(first, motion, joint_map)[1] for motion in motions[1:]]
    overlap = round(2 * transition / first.frame_time) + 1 if transition > 0 else 0  # frames shared by two clips
    joined = first
    seams: list[dict[str, Any]] = []
    up = first.up_axis()
    root_joint = int(np.flatnonzero(first.skeleton.parents < 0)[0])
    for motion in motions[1:]:
        if not same_layout(motion.skeleton, first.skeleton):
            order = match_joints(first.skeleton, motion.skeleton)
            motion = in_layout(reordered(motion, first.skeleton, order), first)
        if abs(motion.frame_time - first.frame_time) > 1e-9 * first.frame_time:
            motion = resample(motion, 1.0 / first.frame_time, interpolation=interpolation)
        if overlap and overlap < 3:
            raise ArgumentError(
                f"a transition of {transition:g} s is shorter than a frame ({first.frame_time:g} s) at this rate"
            )
        if overlap and overlap > min(joined.frame_count, motion.frame_count) - 1:
            raise MotionDataError(
                f"{located(motion.source)}a transition of {transition:g} s overlaps {overlap} frames "
                f"(2 x {transition:g} s) "
                f"and needs clips longer than that (they have {joined.frame_count} and {motion.frame_count} frames)"
            )
        if root == "continue" and root_joint in first.skeleton.position_joints:
            tail = joined[max(joined.frame_count - max(overlap, 2), 0) :]  # the root's place needs its frames alone
            previous = tail.world_transforms()[0][:, root_joint]
            step = previous[-1] - previous[-2] if len(previous) > 1 else np.zeros(3)
            start = motion[:1].world_transforms()[0][0, root_joint]
            shift = (previous[-overlap] if overlap else previous[-1] + step) - start
            shift[up] = 0.0
            motion = _root_shifted(motion, root_joint, shift)
        if overlap:
            start = joined.frame_count - overlap
            joined, seam = _with_transition(joined, motion, overlap)
            seams.append({"start_frame": start, "stop_frame": start + overlap, **seam})
        else:
            joined = Motion(
                first.skeleton, np.concatenate([joined.channel_values, motion.channel_values]), first.frame_time
            )
    return Concatenation(Motion(first.skeleton, joined.channel_values, first.frame_time, first.source), tuple(seams))


def _with_transition(previous: Motion, following: Motion, overlap: int) -> tuple[Motion, dict[str, Any]]:
    """``previous`` then ``following``, their last and first ``overlap`` frames played as one elastic transition
    (eased over its first half); and the seam's footplants and pose change."""
    plan = plan_blend(
        previous[previous.frame_count - overlap :], following[:overlap], replace(BLEND_METRIC, heading="fixed")
    )
    result = blend_with_plan(plan, Transition(0.0, 0.5 * (overlap - 1) * previous.frame_time))
    seam = result.motion
    report = {
        "footplants": result.footplants.report() if result.footplants is not None else None,
        **blend_pose_report(result, plan.first.motion, plan.second.motion),
    }
    after = following[overlap:]
    root = int(np.flatnonzero(previous.skeleton.parents < 0)[0])
    if root in previous.skeleton.position_joints:  # the rest of the clip goes on from where the seam puts it
        shift = seam[-1].world_transforms()[0][0, root] - following[overlap - 1].world_transforms()[0][0, root]
        after = _root_shifted(after, root, shift)
    values = [previous.channel_values[:-overlap], seam.channel_values, after.channel_values]
    return Motion(previous.skeleton, np.concatenate(values), previous.frame_time), report

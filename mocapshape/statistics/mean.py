"""The elastic (Karcher) mean of a set of motions, every motion registered to it (docs/METHOD.md section 15).

:func:`mean` reads every motion through the joint correspondence into the first one's layout, prepares them in one
configuration (analysis curves and node SRVs), starts from the medoid (the motion of least summed squared distance
to the others), iterates :func:`~.karcher.karcher_mean` (register, average the registered SRVs, step), centres the
warps so that their mean is the identity, and turns the mean to face as the first motion does. The mean's SRV is
mapped back by R^-1 from the Karcher mean of the registered start poses, sampled at the mean duration of the inputs
with the first motion's frame time and written in its skeleton; for bone directions each joint's twist is the
chordal mean of the registered inputs' rotations (as a blend takes its inputs'). Footplants hold the mean's feet
where most registered inputs have theirs planted (:mod:`.feet`).

Public names: MeanResult, mean, prepare_set, medoid.
"""

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..elastic import Warp
from ..errors import ArgumentError, MotionDataError, NotConvergedError
from ..feet.correction import Footplants
from ..geometry.heading import rotate
from ..geometry.manifold import Curve
from ..io.bvh import as_motion
from ..io.output import REPORT_VERSION
from ..model.configuration import Configuration
from ..model.correspondence import in_layout
from ..model.metric import Metric
from ..model.motion import Motion
from ..operations.comparison import JointMap, corresponding
from ..operations.prepared import PreparedMotion, configuration_for, prepare
from .curves import mean_curve, placed_starts, point_mean, raw_mean, rotation_mean, sampled_rotations
from .feet import mean_footplants
from .karcher import KarcherState, centred, karcher_mean
from .registration import Registrar, Registration


@dataclass(frozen=True, eq=False)
class MeanResult:
    """The elastic mean of a set of motions and every motion registered to it (:func:`mean`).

    Attributes
    ----------
    motion : Motion
        The mean, in the first motion's skeleton and frame time, facing and starting as the first motion does;
        ``mean_duration`` seconds long.
    inputs : tuple of Motion, (n,)
        The motions as read through the joint correspondence (the first one's joint order).
    names : tuple of str, (n,)
    configuration : Configuration
    q : ndarray, shape (M + 1, d)
        The mean's node SRV on its analysis grid (M + 1 nodes on [0, 1]).
    curve : Curve
        The mean's analysis curve (M + 1 frames).
    warps : tuple of Warp, (n,)
        phi_i from the mean's parameter to motion i's: motion i at ``phi_i(t)`` is registered to the mean at t.
    angles : ndarray, shape (n,)
        Radians about the up axis turning motion i onto the mean.
    distances : ndarray, shape (n,)
        The elastic distance of each motion to the mean.
    projections : ndarray, shape (n, M + 1, d)
        Each motion's registered SRV projected onto the mean's grid (what :func:`~.modes.modes` analyses).
    history : tuple of dict
        Per iterate: energy, gradient norm, step, how each registration was found (:class:`~.karcher.KarcherState`).
    converged : bool
    reason : str
        Why the iteration stopped ("energy", "gradient", "single", "stalled", "iterations").
    start : int
        The index of the motion the iteration started from (the medoid unless given).
    settings : dict
        The tolerances, cap and the iteration's cost (comparisons, seconds).
    footplants : Footplants or None
        What footplant enforcement did to the mean.
    start_pose : Curve or None
        The Karcher mean of the registered start poses of the analysis curves (one frame): where ``curve`` and
        :meth:`motion_of` start.
    twists : ndarray or None, shape (mean frames, rotation joints, 3, 3)
        For bone directions, the chordal mean of the registered inputs' local rotations (each joint's twist).
    """

    motion: Motion
    inputs: tuple[Motion, ...]
    names: tuple[str, ...]
    configuration: Configuration
    q: np.ndarray
    curve: Curve
    warps: tuple[Warp, ...]
    angles: np.ndarray
    distances: np.ndarray
    projections: np.ndarray
    history: tuple[dict[str, Any], ...]
    converged: bool
    reason: str
    start: int
    settings: dict[str, Any] = field(default_factory=dict)
    footplants: Footplants | None = None
    start_pose: Curve | None = None
    twists: np.ndarray | None = None

    @property
    def energy(self) -> float:
        """``sum_i d_i^2``, the squared distances to the mean summed."""
        return float(np.sum(self.distances**2))

    @property
    def iterations(self) -> int:
        """Accepted steps of the iteration."""
        return max(len(self.history) - 1, 0)

    def frames_of(self, i: int) -> np.ndarray:
        """Fractional frames (mean frames,) of input ``i`` registered to each frame of the mean motion."""
        count = self.motion.frame_count
        return self.warps[i](np.linspace(0.0, 1.0, count)) * (self.inputs[i].frame_count - 1)

    def aligned(self, i: int) -> Motion:
        """Input ``i`` retimed onto the mean's frames and frame time (its own channels resampled at its warp, as
        :func:`~mocapshape.operations.alignment.align` writes it: not turned, in its own skeleton)."""
        motion, frames = self.inputs[i], self.frames_of(i)
        own = np.arange(motion.frame_count, dtype=float)
        if (
            len(frames) == len(own)
            and np.allclose(frames, own, atol=1e-9)
            and motion.frame_time == self.motion.frame_time
        ):
            return motion  # on its own frames (its own mean, or a warp that is the identity): as it is
        return motion.sample(frames, frame_time=self.motion.frame_time)

    def motion_of(self, q: np.ndarray, *, footplants: bool = False) -> Motion:
        """The motion of a node SRV ``q`` (M + 1, d) on the mean's grid (a mode, a sample): mapped back by R^-1 from
        the mean's start pose, at the mean motion's frames, in the first input's skeleton (twists the mean's); with
        ``footplants``, its feet held where the inputs' are planted, as the mean's."""
        configuration = self.configuration
        first = self.inputs[0]
        start = self.start_pose if self.start_pose is not None else self.curve.frames(slice(0, 1))
        curve = mean_curve(np.asarray(q, dtype=float), start, configuration, self.motion.frame_count)
        motion = configuration.to_motion(
            curve,
            first,
            frame_time=self.motion.frame_time,
            reference_frames=np.rint(self.frames_of(0)),
            reference_rotations=self.twists,
        )
        if not footplants or len(self.inputs) < 2:
            return motion
        layouts = [in_layout(m, first) for m in self.inputs]
        enforced = mean_footplants(motion, layouts, [self.frames_of(i) for i in range(len(self.inputs))])
        return enforced.motion if enforced is not None else motion

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready report: the iteration's log, every input's distance, heading and warp (input frames per mean
        frame), the settings."""
        return {
            "version": REPORT_VERSION,
            "inputs": list(self.names),
            "frames": self.motion.frame_count,
            "frame_time": self.motion.frame_time,
            "duration": self.motion.duration,
            "start": {"index": self.start, "file": self.names[self.start]},
            "converged": self.converged,
            "stopped_by": self.reason,
            "iterations": self.iterations,
            "energy": self.energy,
            "history": [dict(h) for h in self.history],
            "registered": [
                {
                    "file": name,
                    "distance": float(d),
                    "heading_angle_degrees": math.degrees(float(a)),
                    "frames_of_input": [round(float(f), 4) for f in self.frames_of(i)],
                }
                for i, (name, d, a) in enumerate(zip(self.names, self.distances, self.angles))
            ],
            "settings": self.settings | {"metric": self.configuration.to_dict()},
            "footplants": self.footplants.to_dict() if self.footplants is not None else None,
        }

    def __repr__(self) -> str:
        return (
            f"MeanResult({len(self.inputs)} motions, {self.motion.frame_count} frames, energy={self.energy:.6g}, "
            f"iterations={self.iterations}, converged={self.converged})"
        )


def prepare_set(
    motions: Sequence[Motion | str | Path], metric: Metric | None = None, *, joint_map: JointMap = None
) -> tuple[list[Motion], list[PreparedMotion]]:
    """Every motion read through the joint correspondence into the first one's joint order (raising
    :class:`~mocapshape.errors.SkeletonMismatchError` naming both files where joints do not correspond) and prepared
    in the first one's configuration."""
    read = [as_motion(m) for m in motions]
    if not read:
        raise ArgumentError("a mean needs at least one motion")
    first = read[0]
    inputs = [first] + [corresponding(first, m, joint_map)[1] for m in read[1:]]
    configuration = configuration_for(first, metric)
    _check_durations(read, configuration.metric.max_step)
    return inputs, [prepare(m, configuration=configuration) for m in inputs]


def _check_durations(motions: Sequence[Motion], steepest: int) -> None:
    """Refuse a set whose longest motion lasts more than ``steepest`` (the metric's ``max_step``, the steepest warp
    slope) times its shortest: a registration between them would have to pause the shorter one for most of its
    nodes, so the mean would not be a mean of shapes, and the work grows with the longest (a take averaged with
    clips). Within one Bandai-2 class the ratio is at most 4.6."""
    durations = [m.duration for m in motions]
    longest, shortest = int(np.argmax(durations)), int(np.argmin(durations))
    if durations[shortest] > 0 and durations[longest] > steepest * durations[shortest]:
        raise MotionDataError(
            f"{motions[longest].source or f'motion {longest}'} lasts {durations[longest]:.3g} s, over {steepest} "
            f"times the {durations[shortest]:.3g} s of {motions[shortest].source or f'motion {shortest}'} (the "
            "steepest warp, --max-step): a mean registers whole motions, so cut them to comparable lengths first "
            "(mocapshape cycles, --range)"
        )


def medoid(distances: np.ndarray) -> int:
    """The index whose summed squared distances (row of the symmetric matrix, (n, n)) are least."""
    return int(np.argmin(np.sum(np.asarray(distances) ** 2, axis=1)))


def mean(
    motions: Sequence[Motion | str | Path],
    metric: Metric | None = None,
    *,
    tolerance: float = 1e-3,
    gradient_tolerance: float = 1e-3,
    max_iterations: int = 30,
    start: int | str = "medoid",
    distances: np.ndarray | None = None,
    footplants: bool = True,
    joint_map: JointMap = None,
    jobs: int = 1,
    scheduler: str | None = None,
) -> MeanResult:
    """The elastic (Karcher) mean of ``motions`` on the shape space, and every motion registered to it.

    Parameters
    ----------
    motions : sequence of Motion or path
        At least one; joints correspond by name and parent to the first's (``joint_map`` renames them first).
    metric : Metric, optional
        Geometry and comparison (default ``Metric()``: bone directions, free heading).
    tolerance : float
        Stop when an accepted step lowers the energy by less than this share of it.
    gradient_tolerance : float
        Or when the gradient norm ``|q - q_bar|`` is below this share of ``|q|``.
    max_iterations : int
        At most this many steps; if neither rule has stopped the iteration by then,
        :class:`~mocapshape.errors.NotConvergedError` is raised with the last iterate's result as ``.result``.
    start : "medoid" or int
        The motion to start from.
    distances : ndarray, shape (n, n), optional
        Elastic distances between the motions (for the medoid), if already known.
    footplants : bool
        Hold the mean's planted feet still and on the floor.
    jobs, scheduler : int, str
        Registrations in ``jobs`` local worker processes, or on Dask (``"local"`` or a scheduler's address).

    Returns
    -------
    MeanResult

    Examples
    --------
    >>> import mocapshape
    >>> walk = mocapshape.read("data/fixtures/cmu_12_01_walk.bvh")[1:]
    >>> result = mocapshape.mean([walk[:200], walk[120:320], walk[240:440]])
    >>> result.motion.skeleton is walk.skeleton and result.energy <= result.history[0]["energy"]
    True
    """
    begun = time.perf_counter()
    if max_iterations < 0 or not (tolerance >= 0 and gradient_tolerance >= 0):
        raise ArgumentError("tolerances and the iteration cap must be non-negative numbers")
    inputs, prepared = prepare_set(motions, metric, joint_map=joint_map)
    configuration = prepared[0].configuration
    names = tuple(m.source or f"motion {k}" for k, m in enumerate(inputs))
    n = len(inputs)
    qs, anchors = [p.q for p in prepared], [p.anchors for p in prepared]
    heading, diagonal = configuration.heading, configuration.diagonal
    settings: dict[str, Any] = {
        "tolerance": tolerance,
        "gradient_tolerance": gradient_tolerance,
        "max_iterations": max_iterations,
        "stopping_rule": "relative energy decrease of an accepted step below tolerance, or |q - q_bar| / |q| below "
        "gradient_tolerance; at most max_iterations steps",
        "step_rule": "full Karcher step (s = 1), halved while the energy rises (at most 4 times)",
    }
    if n == 1:
        identity = [Registration(0.0, Warp.identity(), 0.0)]
        state = KarcherState(qs[0], anchors[0], identity, qs[0][None], [_single()], True, "single")
        index = 0
    else:
        registrar = Registrar(qs, anchors, diagonal, heading, configuration.metric, jobs=jobs, scheduler=scheduler)
        if start == "medoid":
            if distances is None:
                distances = registrar.pairwise()
            elif np.shape(distances) != (n, n):
                raise ArgumentError(f"distances must be {n} x {n}, got {np.shape(distances)}")
            index = medoid(distances)
        elif isinstance(start, str):
            raise ArgumentError(f"start must be 'medoid' or an index, got {start!r}")
        else:
            index = int(start)
        if not 0 <= index < n:
            raise ArgumentError(f"start {start!r} is not one of the {n} motions")
        with registrar as work:
            state = karcher_mean(
                work,
                qs[index],
                anchors[index],
                tolerance=tolerance,
                gradient_tolerance=gradient_tolerance,
                max_iterations=max_iterations,
            )
            state = centred(work, state)
            settings["comparisons"] = work.comparisons + (n * (n - 1) // 2 if start == "medoid" else 0)
    settings["seconds"] = time.perf_counter() - begun
    result = _result(inputs, prepared, names, state, index, settings, footplants)
    if not result.converged:
        last = result.history[-1]
        change = (
            (result.history[-2]["energy"] - last["energy"]) / result.history[-2]["energy"]
            if n > 1 and len(result.history) > 1
            else float("nan")
        )
        raise NotConvergedError(
            f"the mean did not converge in {max_iterations} iterations: energy {result.energy:.6g}, last relative "
            f"decrease {change:.3g} (tolerance {tolerance:g}), relative gradient {last['relative_gradient']:.3g} "
            f"(tolerance {gradient_tolerance:g})",
            result,
        )
    return result


def _single() -> dict[str, Any]:
    return {"energy": 0.0, "gradient_norm": 0.0, "relative_gradient": 0.0, "kept": {}, "step": 0.0, "halvings": 0}


def _result(
    inputs: list[Motion],
    prepared: list[PreparedMotion],
    names: tuple[str, ...],
    state: KarcherState,
    index: int,
    settings: dict[str, Any],
    footplants: bool,
) -> MeanResult:
    """The mean as a motion facing as the first input, from the state of the iteration."""
    configuration = prepared[0].configuration
    heading = configuration.heading
    first_angle = state.registrations[0].angle
    angles = np.array([r.angle - first_angle for r in state.registrations])
    q = rotate(state.q, heading, -first_angle)
    projections = np.stack([rotate(p, heading, -first_angle) for p in state.projections])
    warps = tuple(r.warp for r in state.registrations)
    starts = [p.curve.frames(slice(0, 1)) for p in prepared]
    start_pose = point_mean(placed_starts(starts, configuration, angles), configuration)
    first = inputs[0]
    duration = float(np.mean([m.duration for m in inputs]))
    count = max(round(duration / first.frame_time), 1) + 1
    parameters = np.linspace(0.0, 1.0, count)
    shown = [w(parameters) * (m.frame_count - 1) for w, m in zip(warps, inputs)]
    curve = raw_mean(prepared, shown, angles)
    layouts = [in_layout(m, first) for m in inputs]
    twists = None
    if configuration.geometry == "directions":
        twists = rotation_mean(np.stack([sampled_rotations(m, f) for m, f in zip(layouts, shown)]))
    if len(inputs) == 1:  # its own mean, its channel values unchanged
        motion, enforced = first, None
    else:
        motion = configuration.to_motion(
            curve, first, frame_time=first.frame_time, reference_frames=np.rint(shown[0]), reference_rotations=twists
        )
        enforced = mean_footplants(motion, layouts, shown) if footplants else None
    return MeanResult(
        enforced.motion if enforced is not None else motion,
        tuple(inputs),
        names,
        configuration,
        q,
        mean_curve(q, start_pose, configuration, len(q)),
        warps,
        angles,
        np.array([r.distance for r in state.registrations]),
        projections,
        tuple(state.history),
        state.converged,
        state.reason,
        index,
        settings,
        enforced,
        start_pose,
        twists,
    )

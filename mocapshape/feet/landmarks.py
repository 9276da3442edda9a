"""Landmarks: pairs of frames, one in each motion, that the time warp must map onto each other (Bauer,
Eslitzbichler and Grasmair 2017; docs/METHOD.md section 9).

They are hard constraints: the warp passes through every pair exactly
(:func:`~mocapshape.operations.comparison.compare_srvs`
pins the DP at the nearest analysis-grid nodes, then maps each piece between pins onto the exact frames), and each
landmark's *residual* (where the warp sends the first motion's frame, minus the second motion's frame, in frames of
the second motion) is reported.

Where they come from:
- ``"contacts"``: :func:`contact_landmarks` pairs the footstrikes of the same foot in order (see there);
- a file (:func:`read_landmarks`): JSON ``[[first, second], ...]`` (or ``{"landmarks": [...]}``, or objects
  ``{"first": f, "second": g}``), or CSV lines ``first,second`` (a header line and ``#`` comments allowed);
- a list of (first, second) frame pairs in the library.

Frames given and reported are 0-based file frames (a motion sliced from a file knows the file frame of its frame
0, :attr:`~mocapshape.model.motion.Motion.first_frame`; inside, :class:`Landmark` holds frames of each motion as
given); they may be fractional. Pairs must not cross (both frames rise together; ties are allowed) and
must lie inside both motions.

Public names: Landmark, contact_landmarks, read_landmarks, checked_landmarks, landmark_parameters, residuals,
resolve_landmarks, landmark_rows, LandmarkSpec.
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import product
from pathlib import Path
from typing import Any

import numpy as np

from ..elastic import Warp
from ..errors import ArgumentError, MotionDataError
from ..io.tables import is_finite_number, read_number_pairs
from ..model.motion import Motion
from .contacts import Contacts, detect_contacts

LandmarkSpec = str | Sequence[tuple[float, float]] | None  # "contacts", "auto" (blend), pairs of frames, or None


@dataclass(frozen=True)
class Landmark:
    """A pair of frames (first motion, second motion) the warp maps onto each other; ``label`` says where it comes
    from (e.g. "left footstrike 2")."""

    first: float
    second: float
    label: str = ""

    def to_dict(self, residual: float | None = None) -> dict[str, Any]:
        """JSON-ready row, with the residual (frames of the second motion) when given."""
        row: dict[str, Any] = {"first": self.first, "second": self.second, "label": self.label}
        if residual is not None:
            row["residual_frames"] = residual
        return row


def _largest_ordered(pairs: list[tuple[float, float, str, int]], weights: list[float]) -> list[int]:
    """Indices of the heaviest subset of ``pairs`` (first, second, ...) that does not cross (both frames rise
    together; ties allowed): a weighted longest increasing subsequence, O(n^2) for the few events of a clip."""
    order = sorted(range(len(pairs)), key=lambda k: (pairs[k][0], pairs[k][1]))
    best = [0.0] * len(order)
    previous = [-1] * len(order)
    for i, k in enumerate(order):
        best[i] = weights[k]
        for j in range(i):
            if pairs[order[j]][1] <= pairs[k][1] and best[j] + weights[k] > best[i]:
                best[i], previous[i] = best[j] + weights[k], j
    if not order:
        return []
    i = max(range(len(order)), key=lambda m: best[m])
    chosen = []
    while i >= 0:
        chosen.append(order[i])
        i = previous[i]
    return chosen[::-1]


def contact_landmarks(first: Contacts, second: Contacts, *, toe_offs: bool = True) -> list[Landmark]:
    """Contact events of the same foot and kind (footstrikes, and toe-offs unless ``toe_offs`` is False), paired in
    order.

    For each foot and kind, the k-th event of the first motion is paired with the (k + shift)-th of the second:
    with equal counts the shift is 0; with unequal counts it is one of those that pair as many events as possible
    (a leftover event is not a landmark). Pairs must not cross (time runs forwards in both motions), and the order
    of a toe-off and the other foot's footstrike differs between a walk (double support) and a run (flight), so of
    all the pairs the heaviest non-crossing set is kept, a footstrike weighing twice a toe-off; among equally
    heavy choices of shifts and sets, the one whose pairs are nearest in normalized time (frame / (frames - 1)).
    Feet are matched by their joints (both motions have one skeleton).
    """
    channels = []
    for foot in first.feet:
        partner = next((f for f in second.feet if f.leg.ankle == foot.leg.ankle), None)
        if partner is None:
            continue
        kinds = [("footstrike", foot.footstrikes, partner.footstrikes, 2.0)]
        if toe_offs:
            kinds.append(("toe-off", foot.toe_offs, partner.toe_offs, 1.0))
        for kind, events_a, events_b, weight in kinds:
            if not len(events_a) or not len(events_b):
                continue
            count = min(len(events_a), len(events_b))
            choices = []
            for shift in range(-(len(events_a) - count), len(events_b) - count + 1):  # pairs (a[k], b[k + shift])
                ks = [k for k in range(len(events_a)) if 0 <= k + shift < len(events_b)]
                label = f"{foot.leg.side} {kind}"
                choices.append([(float(events_a[k]), float(events_b[k + shift]), label, k, weight) for k in ks])
            channels.append(choices)
    scale_a, scale_b = max(first.frame_count - 1, 1), max(second.frame_count - 1, 1)
    best: list = []
    best_score = (-math.inf, -math.inf)
    for combination in product(*channels):
        pairs = [pair for chosen in combination for pair in chosen]
        kept = [pairs[k] for k in _largest_ordered([p[:4] for p in pairs], [p[4] for p in pairs])]
        score = (sum(p[4] for p in kept), -sum(abs(p[0] / scale_a - p[1] / scale_b) for p in kept))
        if score > best_score:
            best, best_score = kept, score
    return [Landmark(a, b, f"{label} {k + 1}") for a, b, label, k, _ in sorted(best, key=lambda p: (p[0], p[1]))]


def read_landmarks(path: str | Path) -> list[Landmark]:
    """Frame pairs from a JSON or CSV file (see the module docstring); one clear error for a bad file."""
    pairs = read_number_pairs(
        path,
        what="landmarks file",
        columns=("first", "second"),
        item="pair",
        json_key="landmarks",
        missing_hint=" (give 'contacts' or a JSON/CSV file of frame pairs)",
    )
    return [Landmark(first, second, label) for first, second, label in pairs]


def checked_landmarks(
    landmarks: Sequence[Landmark] | Sequence[tuple[float, float]], first_frames: int, second_frames: int
) -> list[Landmark]:
    """Landmarks (or plain pairs) checked against motions of ``first_frames`` and ``second_frames`` frames: inside
    both and not crossing; sorted. Raises :class:`ArgumentError` for a pair that is not two numbers and
    :class:`MotionDataError` for pairs outside the motions or crossing."""
    result = []
    for item in landmarks:
        if isinstance(item, Landmark):
            result.append(item)
            continue
        if isinstance(item, str) or not isinstance(item, Sequence) or len(item) != 2:
            raise ArgumentError(f"a landmark is a pair of frames (first, second), got {item!r}")
        if not (is_finite_number(item[0]) and is_finite_number(item[1])):
            raise ArgumentError(f"landmark frames must be finite numbers, got {item!r}")
        result.append(Landmark(float(item[0]), float(item[1]), f"pair {len(result) + 1}"))
    for mark in result:
        if not (0 <= mark.first <= first_frames - 1 and 0 <= mark.second <= second_frames - 1):
            raise MotionDataError(
                f"{mark.label or 'landmark'}: frames ({mark.first:g}, {mark.second:g}) are outside the motions "
                f"(frames 0..{first_frames - 1} and 0..{second_frames - 1})"
            )
    result.sort(key=lambda mark: (mark.first, mark.second))
    for a, b in zip(result, result[1:]):
        if b.second < a.second:
            raise MotionDataError(
                f"landmarks ({a.first:g}, {a.second:g}) and ({b.first:g}, {b.second:g}) cross: a time warp cannot "
                "pass through both"
            )
    return result


def landmark_parameters(
    landmarks: Sequence[Landmark], first_frames: int, second_frames: int
) -> list[tuple[float, float]]:
    """The landmarks as curve parameters (t_first, t_second) in [0, 1]: frame / (frames - 1)."""
    return [(m.first / max(first_frames - 1, 1), m.second / max(second_frames - 1, 1)) for m in landmarks]


def residuals(warp: Warp, landmarks: Sequence[Landmark], first_frames: int, second_frames: int) -> list[float]:
    """Per landmark, how far the warp path passes from it along the second motion, in its frames: 0 when the path
    goes through it (also on a vertical piece, where the warp passes over a stretch of the second motion at one
    instant of the first), else the nearest frame of the second motion the path shows at the first frame, minus
    the landmark's."""
    t, phi = np.asarray(warp.t, float), np.asarray(warp.phi, float)
    result = []
    for mark in landmarks:
        at = mark.first / max(first_frames - 1, 1)
        left, right = np.searchsorted(t, at, "left"), np.searchsorted(t, at, "right") - 1
        if right >= left:  # knots at this instant: the path covers phi[left] .. phi[right]
            low, high = phi[left], phi[right]
        else:
            low = high = float(np.interp(at, t, phi))
        target = mark.second / max(second_frames - 1, 1)
        shown = min(max(target, low), high)
        result.append(float((shown - target) * (second_frames - 1)))
    return result


def resolve_landmarks(
    spec: LandmarkSpec,
    first: Motion,
    second: Motion,
    *,
    contacts: tuple[Contacts | None, Contacts | None] | None = None,
) -> list[Landmark]:
    """The landmarks ``spec`` names for two motions, checked.

    ``spec`` is None (none), ``"contacts"`` (footstrikes paired by :func:`contact_landmarks`; an error when there
    are none to pair), ``"auto"`` (the same, or none when either motion shows no footstrike or has no feet), or a
    sequence of :class:`Landmark` or (first, second) frame pairs. ``contacts`` are both motions' contacts when
    already known.
    """
    if spec is None:
        return []
    if isinstance(spec, str):
        if spec not in ("contacts", "auto"):
            raise ArgumentError(f"landmarks must be 'contacts', 'auto', None or frame pairs, got {spec!r}")
        try:
            found = [
                c if c is not None else detect_contacts(m) for c, m in zip(contacts or (None, None), (first, second))
            ]
        except MotionDataError:
            if spec == "auto":
                return []
            raise
        pairs = contact_landmarks(found[0], found[1])
        if not pairs and spec == "contacts":
            raise MotionDataError(
                f"{first.source or 'first motion'} and {second.source or 'second motion'}: no footstrikes of one foot "
                "in both motions to pair as landmarks"
            )
        return checked_landmarks(pairs, first.frame_count, second.frame_count)
    return checked_landmarks(
        [_in_motion_frames(mark, first.first_frame, second.first_frame) for mark in spec],
        first.frame_count,
        second.frame_count,
    )


def _in_motion_frames(mark: Any, first_offset: int, second_offset: int) -> Any:
    """A given landmark (file frames: a Landmark or a pair) in frames of both motions; other items unchanged (for
    :func:`checked_landmarks` to refuse)."""
    if not first_offset and not second_offset:
        return mark
    if isinstance(mark, Landmark):
        return Landmark(mark.first - first_offset, mark.second - second_offset, mark.label)
    try:
        first, second = mark
        return (first - first_offset, second - second_offset)
    except (TypeError, ValueError):
        return mark


def landmark_rows(
    marks: Sequence[Landmark], found: Sequence[float], first_frames: tuple[int, int] = (0, 0)
) -> list[dict[str, Any]]:
    """JSON-ready rows of landmarks with their residuals, in file frames (``first_frames``: the file frame of each
    motion's frame 0)."""
    return [
        {**mark.to_dict(residual), "first": mark.first + first_frames[0], "second": mark.second + first_frames[1]}
        for mark, residual in zip(marks, found)
    ]

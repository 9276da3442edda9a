"""Window matching (METHOD.md section 13): the shorter motion against its best window of the longer one.

``match="window"`` compares the shorter motion (in seconds of its analysis curve) whole, its ends fixed, with a
window [a, b] of the longer one: the elastic DP with both ends of the longer's axis free
(:meth:`~mocapshape.elastic.Ends.window`), so what the longer motion does before and after the window costs nothing.
Under the SRV metric a window's energy is the longer curve's length over it, so a short window of little motion
can be cheap whatever it holds; the window is therefore at least ``MINIMUM_WINDOW`` (half) of the shorter's
duration. The DP cannot impose that bound itself (the cost of a cell does not record where its path began), so
where the free window is shorter, windows of exactly the minimum length are searched with fixed ends on slices of
the longer's analysis curve (each slice the whole curve of its own problem, its SRV scaled by the square root of its
share of the parameter): every ``stride`` nodes first, then node by node around the best, and the cheapest is
kept. A bounded problem whose free optimum is shorter than the bound has its optimum on the bound, which is why only
that length is searched; the search is a few dozen small fixed-ends DPs.

``match="whole"`` (the default everywhere) is the usual fixed-ends distance. ``"auto"`` is the window where the
longer motion's duration is more than ``WINDOW_RATIO`` (1.5) times the shorter's, else whole. It is not the
batch's default: a window distance is smaller the shorter the query is, so in one ranking with whole distances the
short clips become everyone's neighbours; on Bandai-Namco-1 leave-one-out 1-NN fell from 95.8% (whole) to 70.8%
(auto 1.5) and was still 83.3% at ratio 10 (``bench/bench_match.py``; README.md, Method notes).

Public names: MATCHES, BATCH_MATCHES, WINDOW_RATIO, MINIMUM_WINDOW, Window, analysis_span, uses_window,
compare_matched, compare_prepared_matched, prepared_span.
"""

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..elastic import ElasticResult, Ends, Warp
from ..errors import ArgumentError
from ..geometry.heading import Heading
from ..model.metric import Metric
from .comparison import Comparison, compare_srvs
from .prepared import PreparedMotion

MATCHES = ("whole", "window")
BATCH_MATCHES = ("auto", "whole", "window")
WINDOW_RATIO = 1.5  # "auto": window matching where the longer motion lasts more than this times the shorter
MINIMUM_WINDOW = 0.5  # the window is at least this share of the shorter motion's duration


@dataclass(frozen=True)
class Window:
    """The window of the longer motion that the shorter one was matched with.

    Attributes
    ----------
    axis : int
        Whose window: 0 the first motion's, 1 the second's.
    start, stop : float
        Its ends as parameters in [0, 1] of that motion's analysis curve.
    span : float
        Seconds that motion's analysis curve covers (parameter 1 is ``span`` seconds after its first frame).
    frame_time : float
        That motion's seconds per file frame.
    searched : bool
        The free-ends window was shorter than the minimum, so the minimum-length windows were searched.
    minimum : float
        The least window length allowed, in seconds.
    """

    axis: int
    start: float
    stop: float
    span: float
    frame_time: float
    searched: bool = False
    minimum: float = 0.0

    @property
    def seconds(self) -> tuple[float, float]:
        """The window in seconds from that motion's first frame."""
        return self.start * self.span, self.stop * self.span

    def frames(self, offset: int = 0) -> tuple[float, float]:
        """The window in (fractional) frames of that motion, plus ``offset`` (its first frame in the file)."""
        first, last = self.seconds
        return first / self.frame_time + offset, last / self.frame_time + offset

    def to_dict(self, offset: int = 0) -> dict[str, Any]:
        """JSON-ready: whose window, in file frames and seconds, and whether the minimum was enforced."""
        (first, last), (begin, end) = self.frames(offset), self.seconds
        return {
            "motion": "first" if self.axis == 0 else "second",
            "start_frame": first,
            "stop_frame": last,
            "start_seconds": begin,
            "stop_seconds": end,
            "minimum_seconds": self.minimum,
            "minimum_enforced": self.searched,
        }


def analysis_span(q: np.ndarray, rate: float, duration: float) -> float:
    """Seconds covered by an analysis curve of node SRV ``q`` at ``rate`` Hz (0: the file's frames) of a motion
    lasting ``duration`` seconds (:func:`~mocapshape.geometry.smoothing.resample`: whole intervals of 1 / rate)."""
    if rate <= 0:
        return float(duration)
    return float(min((len(q) - 1) / rate, duration)) if duration > 0 else (len(q) - 1) / rate


def uses_window(match: str, spans: tuple[float, float], ratio: float = WINDOW_RATIO) -> bool:
    """Whether ``match`` ("whole", "window" or "auto") compares a pair of these durations by window."""
    if match not in BATCH_MATCHES:
        raise ArgumentError(f"match must be one of {', '.join(BATCH_MATCHES)}, got {match!r}")
    if match == "auto":
        shorter, longer = sorted(spans)
        return longer > ratio * shorter
    return match == "window"


def compare_matched(
    q_a: np.ndarray,
    q_b: np.ndarray,
    diagonal: np.ndarray,
    metric: Metric,
    *,
    match: str,
    spans: tuple[float, float],
    frame_times: tuple[float, float] = (1.0, 1.0),
    heading: Heading | None = None,
    anchors: tuple[np.ndarray, np.ndarray] | None = None,
    both_directions: bool = False,
    minimum: float = MINIMUM_WINDOW,
) -> tuple[Comparison, Window | None]:
    """:func:`~mocapshape.operations.comparison.compare_srvs` of the whole curves, or (per ``match``, see
    :func:`uses_window`) of the shorter against its best window of the longer, at least ``minimum`` of the shorter's
    duration. ``spans`` are the curves' durations (s, :func:`analysis_span`), ``frame_times`` their files'. Returns
    the comparison (with a window, its forward warp spans the window on the longer's axis) and the window."""
    settings: dict[str, Any] = {"heading": heading, "anchors": anchors}
    if not uses_window(match, spans):
        return compare_srvs(q_a, q_b, diagonal, metric, both_directions=both_directions, **settings), None
    if not metric.align:
        raise ArgumentError("window matching finds the window by the time warp: it needs elastic alignment")
    axis = 0 if spans[0] > spans[1] else 1
    q_long = q_a if axis == 0 else q_b
    n_long = len(q_long) - 1
    shortest = minimum * min(spans)
    length = min(n_long, max(1, math.ceil(shortest / spans[axis] * n_long - 1e-9)))
    free = min(
        (
            compare_srvs(q_a, q_b, diagonal, metric, ends=Ends.window(axis), both_directions=both_directions, **start)
            for start in _starts(metric, heading, anchors)
        ),
        key=lambda comparison: comparison.distance,
    )
    start, stop = free.forward.warp.window(axis)
    window = Window(axis, start, stop, spans[axis], frame_times[axis], False, shortest)
    if (stop - start) * n_long >= length - 1e-9:
        return free, window

    if anchors is not None and heading is not None:  # the slices start from the free window's angle
        settings["anchors"] = _aimed(free.angle, heading.up)

    def on_slice(first: int, both: bool = False) -> Comparison:
        piece = q_long[first : first + length + 1] * math.sqrt(length / n_long)
        first_q, second_q = (q_a, piece) if axis == 1 else (piece, q_b)
        return compare_srvs(first_q, second_q, diagonal, metric, both_directions=both, **settings)

    stride = max(1, length // 8)
    costs = {first: on_slice(first).distance for first in range(0, n_long - length + 1, stride)}
    best = min(costs, key=costs.__getitem__)
    for first in range(max(0, best - stride + 1), min(n_long - length, best + stride - 1) + 1):
        if first not in costs:
            costs[first] = on_slice(first).distance
    best = min(costs, key=costs.__getitem__)
    found = on_slice(best, both_directions)
    low, high = best / n_long, (best + length) / n_long
    comparison = replace(
        found,
        forward=_placed(found.forward, axis, low, high),
        backward=_placed(found.backward, 1 - axis, low, high) if found.backward is not None else None,
        unaligned=free.unaligned,
    )
    return comparison, Window(axis, low, high, spans[axis], frame_times[axis], True, shortest)


START_TURNS = 4  # free heading: the free window is searched from the anchors' angle plus k quarter turns


def _starts(metric: Metric, heading: Heading | None, anchors: tuple[np.ndarray, np.ndarray] | None) -> list[dict]:
    """The settings of each start of the free-window search. The anchors are averages over each whole motion, so
    where the longer one turns, their angle need not be the window's: with a free heading the search also starts a
    quarter, half and three quarters of a turn from it, and the cheapest is kept."""
    if anchors is None or heading is None or metric.heading != "free" or not np.any(heading.factors):
        return [{"heading": heading, "anchors": anchors}]
    return [
        {"heading": heading, "anchors": (anchors[0], _turn(anchors[1], heading.up, -2 * math.pi * k / START_TURNS))}
        for k in range(START_TURNS)
    ]


def _turn(vectors: np.ndarray, up: int, angle: float) -> np.ndarray:
    """Vectors (k, 3) turned by ``angle`` radians about the axis ``up`` (the sense of ``anchor_angle``)."""
    first, second = (up + 1) % 3, (up + 2) % 3
    turned = np.array(vectors, dtype=float)
    x, y = vectors[:, first], vectors[:, second]
    turned[:, first], turned[:, second] = np.cos(angle) * x - np.sin(angle) * y, np.sin(angle) * x + np.cos(angle) * y
    return turned


def _aimed(angle: float, up: int) -> tuple[np.ndarray, np.ndarray]:
    """Anchors whose angle (``anchor_angle``) is ``angle``: the search starts there."""
    unit = np.zeros((1, 3))
    unit[0, (up + 1) % 3] = 1.0
    return _turn(unit, up, angle), unit


def _placed(result: ElasticResult, axis: int, low: float, high: float) -> ElasticResult:
    """A result on a slice [low, high] of one axis, its warp moved onto that axis's whole parameter."""
    t, phi = np.asarray(result.warp.t, float), np.asarray(result.warp.phi, float)
    if axis == 0:
        t = low + t * (high - low)
    else:
        phi = low + phi * (high - low)
    return replace(result, warp=Warp(t, phi))


def prepared_span(motion: PreparedMotion) -> float:
    """Seconds covered by a prepared motion's analysis curve."""
    return analysis_span(motion.q, motion.configuration.metric.analysis_rate, motion.motion.duration)


def compare_prepared_matched(
    a: PreparedMotion, b: PreparedMotion, match: str, *, both_directions: bool = False
) -> tuple[Comparison, Window | None]:
    """:func:`compare_matched` of two motions prepared in one configuration."""
    configuration = a.configuration
    return compare_matched(
        a.q,
        b.q,
        configuration.diagonal,
        configuration.metric,
        match=match,
        spans=(prepared_span(a), prepared_span(b)),
        frame_times=(a.motion.frame_time, b.motion.frame_time),
        heading=configuration.heading,
        anchors=(a.anchors, b.anchors),
        both_directions=both_directions,
    )

"""What a search returns: each match (:class:`Match`) and the list of them with the search's figures (:class:`Matches`).

Public names: Match, Matches, TakeProfile.
"""

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..elastic import Warp


@dataclass(frozen=True)
class Match:
    """One window of a take matched to a query.

    Attributes
    ----------
    query, take : str or None
        The sources (file names, with a frame range where one was kept) of the query and of the take.
    query_index, take_index : int
        Their positions in the search's lists.
    rank : int
        1 for the best match of its query.
    start_frame, stop_frame : int
        The window in file frames of the take, ``start:stop`` (stop exclusive: the last matched frame is stop - 1).
    start_seconds, stop_seconds : float
        The window's ends in seconds of the take's file (file frame times frame time, at the exact ends found).
    distance : float
        The elastic distance from the query to the window (free heading, the metric's geometry), as ``distance``
        computes it for the query against the cut window (its analysis curve taken from the take's).
    angle : float
        The turn about the up axis (radians) that brings the window onto the query.
    warp : Warp
        The warp from the query's parameter to the window's: ``window(phi(t))`` is matched to ``query(t)``, both on
        [0, 1].
    frame_time : float
        The take's seconds per frame.
    """

    query: str | None
    take: str | None
    query_index: int
    take_index: int
    rank: int
    start_frame: int
    stop_frame: int
    start_seconds: float
    stop_seconds: float
    distance: float
    angle: float
    warp: Warp
    frame_time: float

    @property
    def seconds(self) -> float:
        """The window's duration in seconds."""
        return self.stop_seconds - self.start_seconds

    def to_dict(self, warp: bool = False) -> dict[str, Any]:
        """JSON-ready: query, take, rank, file frames and seconds, distance, heading angle in degrees; with
        ``warp``, its knots (query parameter t and window parameter phi, both on [0, 1])."""
        document: dict[str, Any] = {
            "query": self.query,
            "take": self.take,
            "rank": self.rank,
            "start_frame": self.start_frame,
            "stop_frame": self.stop_frame,
            "start_seconds": self.start_seconds,
            "stop_seconds": self.stop_seconds,
            "seconds": self.seconds,
            "distance": self.distance,
            "heading_angle_degrees": math.degrees(self.angle),
        }
        if warp:
            document["warp"] = {"t": self.warp.t.tolist(), "phi": self.warp.phi.tolist()}
        return document

    def __repr__(self) -> str:
        return (
            f"Match(rank={self.rank}, take={self.take!r}, frames {self.start_frame}:{self.stop_frame}, "
            f"distance={self.distance:.6g}, angle={math.degrees(self.angle):.3g} deg)"
        )


@dataclass(frozen=True, eq=False)
class TakeProfile:
    """The screening profile of one query along one take, for plots and reports.

    Attributes
    ----------
    query_index, take_index : int
    seconds : ndarray, shape (P,)
        Seconds of the take's file at each profile node (a window ending there).
    values : ndarray, shape (P,)
        The screen's squared distance of the best window ending there (inf where none fits).
    candidates, refined : int
        Windows proposed by the screen, and how many of them were solved exactly (the others were pruned by the
        lower bound).
    skipped : str or None
        Why the take was not searched (shorter than the shortest window), else None.
    take : str or None
        The take's source.
    """

    query_index: int
    take_index: int
    seconds: np.ndarray
    values: np.ndarray
    candidates: int = 0
    refined: int = 0
    skipped: str | None = None
    take: str | None = None


@dataclass(eq=False)
class _Figures:
    profiles: list[TakeProfile] = field(default_factory=list)
    settings: dict[str, Any] = field(default_factory=dict)


class Matches(list):
    """The matches of a search (a list of :class:`Match`, each query's best first, queries in order), with its
    settings and, per query and take, the screening profile and how many candidates were pruned."""

    def __init__(self, matches: list[Match], profiles: list[TakeProfile], settings: dict[str, Any]):
        super().__init__(matches)
        self._figures = _Figures(profiles, settings)

    @property
    def profiles(self) -> list[TakeProfile]:
        """Per query and take searched: the :class:`TakeProfile`."""
        return self._figures.profiles

    @property
    def settings(self) -> dict[str, Any]:
        """The search's settings (window bounds in seconds, overlap, K, the screen's rate and slopes, the metric)."""
        return self._figures.settings

    @property
    def pruned(self) -> float:
        """The share of the screen's candidates that the lower bound ruled out without solving them (0 to 1)."""
        candidates = sum(p.candidates for p in self.profiles)
        return 1.0 - sum(p.refined for p in self.profiles) / candidates if candidates else 0.0

    @property
    def skipped(self) -> list[str]:
        """One line per take that was not searched, and why."""
        return [p.skipped for p in self.profiles if p.skipped]

    def to_dict(self, warp: bool = False) -> dict[str, Any]:
        """JSON-ready: the settings, the matches (:meth:`Match.to_dict`), the candidates, refined and pruned
        counts, and the skipped takes."""
        candidates = sum(p.candidates for p in self.profiles)
        refined = sum(p.refined for p in self.profiles)
        return {
            "settings": self.settings,
            "units": "file frames of each take, start:stop with stop exclusive; seconds of the take's file; "
            "heading angle in degrees (the turn of the window onto the query)",
            "matches": [match.to_dict(warp) for match in self],
            "candidates": candidates,
            "refined": refined,
            "pruned_fraction": self.pruned,
            "skipped": self.skipped,
        }

    def to_csv(self) -> str:
        """One row per match: query, take, rank, frames, seconds, distance, heading angle."""
        header = ["query", "take", "rank", "start_frame", "stop_frame", "start_seconds", "stop_seconds"]
        header += ["distance", "heading_angle_degrees"]
        lines = [",".join(header)]
        for match in self:
            row = match.to_dict()
            lines.append(",".join(_cell(row[key]) for key in header))
        return "\n".join(lines) + "\n"

    def __repr__(self) -> str:
        best = f", best {self[0].distance:.6g}" if self else ""
        return f"Matches({len(self)} matches in {len({p.take_index for p in self.profiles})} takes{best})"


def _cell(value: Any) -> str:
    """A CSV cell: floats in full, None empty, text quoted where it holds a comma or a quote."""
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    text = str(value)
    return '"' + text.replace('"', '""') + '"' if any(c in text for c in ',"\n') else text

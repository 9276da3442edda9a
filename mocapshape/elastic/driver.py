"""The elastic distance: landmarks split the problem into pieces, each solved by the DP (whole or coarse-to-fine),
the warp found priced exactly and compared with the identity.

Public names: ElasticResult, elastic_distance.
"""

from dataclasses import dataclass

import numpy as np

from ..errors import ArgumentError
from .band import BAND, _solve
from .warp import FIXED, Ends, Warp, warp_cost


@dataclass(frozen=True)
class ElasticResult:
    """The elastic distance with its warp.

    Attributes
    ----------
    distance : float
        ``|| q0 - (q1 o phi) sqrt(phi') ||`` for ``warp``, evaluated exactly.
    warp : Warp
        The optimal warp found, acting on the second curve; with free ends its :meth:`Warp.window` is the window.
    per_coordinate : ndarray, shape (d,)
        The squared distance split by coordinate (it sums to ``distance ** 2``).
    refinements : int
        How many times the coarse-to-fine band was widened because the path touched its edge.
    fallback : bool
        The identity warp (off the grid when the frame counts differ) was cheaper than every grid path, so it is
        the warp returned; reports say so.
    """

    distance: float
    warp: Warp
    per_coordinate: np.ndarray
    refinements: int = 0
    fallback: bool = False

    def to_dict(self) -> dict:
        """JSON-ready: the distance, the warp as its nodes (t, phi on [0, 1]), the refinements and the fallback."""
        return {
            "distance": float(self.distance),
            "warp": {"t": self.warp.t.tolist(), "phi": self.warp.phi.tolist()},
            "refinements": self.refinements,
            "fallback": self.fallback,
        }

    def __repr__(self) -> str:
        return (
            f"ElasticResult(distance={self.distance:.6g}, warp nodes={len(self.warp.t)}, "
            f"refinements={self.refinements}, fallback={self.fallback})"
        )


def _pins(landmarks, n0: int, n1: int, ends: Ends = FIXED) -> tuple[list[tuple[int, int]], list[Ends]]:
    """(0, 0), the landmark grid points sorted, (n0, n1), and the ends of each piece between consecutive ones.

    The points must rise in both coordinates (ties allowed). The first piece has the free start of ``ends`` and the
    last its free end (there (0, 0) and (n0, n1) bound the piece but do not pin it), unless a landmark is (0, 0) or
    (n0, n1): it fixes that end.
    """
    points = sorted({(int(i), int(j)) for i, j in (landmarks or ())})
    pins = [(0, 0)] + [p for p in points if p not in ((0, 0), (n0, n1))] + [(n0, n1)]
    for (ia, ja), (ib, jb) in zip(pins[:-1], pins[1:]):
        if not (0 <= ia <= ib <= n0 and 0 <= ja <= jb <= n1):
            raise ArgumentError(f"landmarks {(ia, ja)} and {(ib, jb)} cross: a warp cannot pass through both")
    none = (False, False)
    ends = Ends(none if (0, 0) in points else ends.start_free, none if (n0, n1) in points else ends.end_free)
    return pins, [ends.piece(k == 0, k == len(pins) - 2) for k in range(len(pins) - 1)]


def _solve_piece(q0, q1, diagonal, n0, n1, max_step, band, coarse_to_fine, ends: Ends = FIXED):
    """The optimal path through one piece between landmarks, in the piece's grid, and its refinements.

    A piece spanning m0 of q0's n0 intervals and m1 of q1's n1 is the whole problem for its own curves with q1
    scaled by ``sqrt((m1 / n1) / (m0 / n0))`` (the cost scales by m0 / n0), so it is solved like one; ``q0`` and
    ``q1`` are the piece's node values (m0 + 1, d) and (m1 + 1, d); ``ends`` its boundary conditions.
    """
    m0, m1 = len(q0) - 1, len(q1) - 1
    if m0 == 0 or m1 == 0:  # a pure pause or pass-over
        path_i = np.zeros(m1 + 1, np.int64) if m0 == 0 else np.arange(m0 + 1)
        path_j = np.arange(m1 + 1) if m0 == 0 else np.zeros(m0 + 1, np.int64)
        axis = 1 if m0 == 0 else 0  # the axis it moves along: free ends there make it a single point, at cost 0
        if ends.start_free[axis] or ends.end_free[axis]:
            keep = slice(-1, None) if ends.start_free[axis] else slice(0, 1)
            path_i, path_j = path_i[keep], path_j[keep]
        return path_i, path_j, 0
    ratio = (m1 / n1) / (m0 / n0)
    scaled = q1 if ratio == 1.0 else q1 * np.sqrt(ratio)
    return _solve(q0, scaled, diagonal, max_step, band, coarse_to_fine, ends=ends)


def elastic_distance(
    q0: np.ndarray,
    q1: np.ndarray,
    diagonal: np.ndarray,
    *,
    max_step: int = 7,
    coarse_to_fine: bool = True,
    band: int = BAND,
    identity_cost: np.ndarray | None = None,
    landmarks: list[tuple[int, int]] | None = None,
    ends: Ends = FIXED,
) -> ElasticResult:
    """The elastic distance from q0 (N0, d) to q1 (N1, d), the warp acting on q1.

    Parameters
    ----------
    q0, q1 : ndarray, shapes (N0 + 1, d) and (N1 + 1, d)
        SRV node values at t_k = k / N, linear between nodes.
    diagonal : ndarray, shape (d,)
        The inner product.
    max_step : int
        Slopes (a, b) with a, b <= max_step, besides the flat steps.
    coarse_to_fine : bool
        Solve large tables coarse-to-fine in a band (refined until the optimum is inside it); else the full table.
    band : int
        Initial half-width, in grid cells, of the band around the coarse path.
    identity_cost : ndarray, shape (d,), optional
        ``warp_cost`` of the identity warp, if already known.
    landmarks : list of (i, j), optional
        Grid points (nodes i of q0 and j of q1) the warp must pass through.
    ends : Ends
        Which ends are free (default all fixed: phi(0) = 0, phi(1) = 1). ``Ends.window()`` frees both ends of
        q1's axis: the best window [a, b] of q1 for q0, ``result.warp.window()``. The parts of the curves outside
        the window cost nothing; the window's length is not bounded (see :class:`Ends`).

    Returns
    -------
    ElasticResult
        Its distance is evaluated exactly for the warp found. Without landmarks it is never more than d_P (the
        identity warp, off the grid when N0 != N1, is taken where it is better).
    """
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    n0, n1 = len(q0) - 1, len(q1) - 1
    pins, piece_ends = _pins(landmarks, n0, n1, ends)
    path_i, path_j, refinements = [], [], 0
    for k, ((ia, ja), (ib, jb)) in enumerate(zip(pins[:-1], pins[1:])):
        piece = q0[ia : ib + 1], q1[ja : jb + 1]
        settings = max_step, band, coarse_to_fine
        piece_i, piece_j, refined = _solve_piece(*piece, diagonal, n0, n1, *settings, ends=piece_ends[k])
        path_i.append(piece_i[k > 0 :] + ia)  # each piece after the first starts where the last one ended
        path_j.append(piece_j[k > 0 :] + ja)
        refinements += refined
    found = Warp(np.concatenate(path_i) / n0, np.concatenate(path_j) / n1)
    per_coordinate = warp_cost(q0, q1, diagonal, found)
    fallback = False
    if landmarks is None:
        if identity_cost is None:
            identity_cost = warp_cost(q0, q1, diagonal, Warp.identity())
        if identity_cost.sum() < per_coordinate.sum():
            found, per_coordinate, fallback = Warp.identity(), identity_cost, True
    return ElasticResult(float(np.sqrt(max(per_coordinate.sum(), 0.0))), found, per_coordinate, refinements, fallback)

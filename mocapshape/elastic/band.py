"""The coarse-to-fine scheme: guide paths from the curves at half resolution, the band around a path, and the band
widened wherever the optimum touches its edge; small tables are solved whole.

Public names: FULL_TABLE_CELLS, BAND.
"""

import numpy as np

from ._kernel import _coarsen
from .table import _Curves, _optimal_path
from .warp import FIXED, Ends

FULL_TABLE_CELLS = 160 * 160  # above this many grid cells the coarse-to-fine scheme is used (when allowed)
COARSE_MAX_STEP = 4  # slopes of the half-resolution levels of a guide too large to solve whole
GUIDE_MAX_STEP = 2  # slopes of the guide solved whole (3 slopes and the flat steps: about 20 stencil terms a cell)
GUIDE_TABLE_CELLS = 1500 * 1500  # the largest table solved whole for a guide (its tables take 10 bytes a cell)
MAX_REFINEMENTS = 8  # band doublings before the full table is solved
# Half-width of the first band around the guides, in grid cells. 16 rather than 12: on the 511 real pairs of the
# exactness sweep (tests/test_real_capture.py) the band needed fewer widenings (124 pairs against 171) and the excess
# over the full table fell (mean 0.022 % against 0.035 %, worst 0.61 % against 0.92 %); on the 250- to 1000-node pairs
# of bench/bench_align.py none is widened (each was once at 12), which took 40 % off the time at 500 nodes. Wider is
# not better everywhere: at 18 and 20 the mean excess falls further but one pair ends 1.11 % above the full table.
BAND = 16


def _band_around(path_t, path_phi, n0, n1, band, ends: Ends = FIXED):
    """For rows 0..n0, the column range within ``band`` cells of the path (t, phi) scaled to the grid.

    The bounds are non-decreasing and consecutive rows overlap, so the band always holds a path of flat steps from
    a start cell of ``ends`` to an end cell: row 0 reaches column 0 and row n0 column n1 unless the second curve's
    start or end is free (then the band is around the path there too, and a path on its edge widens it).
    """
    centre = np.interp(np.arange(n0 + 1) / n0, path_t, path_phi) * n1
    # the path between rows can move faster than one column per row: widen by the local slope too
    spread = np.abs(np.gradient(centre)) + band
    lower = np.clip(np.floor(centre - spread), 0, n1).astype(np.int64)
    upper = np.clip(np.ceil(centre + spread), 0, n1).astype(np.int64)
    lower, upper = np.minimum.accumulate(lower[::-1])[::-1], np.maximum.accumulate(upper)
    if not ends.start_free[1]:
        lower[0] = 0
    if not ends.end_free[1]:
        upper[-1] = n1
    lower[1:] = np.minimum(lower[1:], upper[:-1])
    return lower, upper


def _touches_edge(path_i, path_j, lower, upper, n1) -> bool:
    """Whether the path meets a band edge that is not the table's own (so the band may have constrained it)."""
    low, high = lower[path_i], upper[path_i]
    return bool(np.any((path_j == low) & (low > 0)) or np.any((path_j == high) & (high < n1)))


def _guides(q0, q1, diagonal, band, ends: Ends = FIXED):
    """Paths (t, phi) to build the band on, from the curves with half the nodes, found in two ways that fail
    differently: with the slopes of the coarse levels, coarse-to-fine again (recursively); and over the whole
    half-size table with the guide's few steps (slopes with a, b <= ``GUIDE_MAX_STEP`` and the flat steps), which
    cannot be misled by a coarser level. The band is the union of the bands around both, so it holds the optimum's
    basin when either finds it (on the 511 real pairs of the exactness sweep, band 16, the worst excess over the full
    table is 2.0 % with the first guide alone, 3.6 % with the second alone and 0.61 % with both)."""
    half0, half1 = _coarsen(q0), _coarsen(q1)
    curves = _Curves.of(half0, half1, diagonal)
    coarse_i, coarse_j, _ = _solve(half0, half1, diagonal, COARSE_MAX_STEP, band, True, curves, ends)
    m0, m1 = len(half0) - 1, len(half1) - 1
    guides = [(coarse_i / m0, coarse_j / m1)]
    if (m0 + 1) * (m1 + 1) <= GUIDE_TABLE_CELLS:
        full = np.zeros(m0 + 1, np.int64), np.full(m0 + 1, m1, np.int64)
        guide_i, guide_j = _optimal_path(curves, GUIDE_MAX_STEP, *full, ends)
        guides.append((guide_i / m0, guide_j / m1))
    return guides


def _solve(q0, q1, diagonal, max_step, band, coarse_to_fine, curves=None, ends: Ends = FIXED):
    """Grid path (i, j) of the optimal warp with the boundary conditions ``ends`` and the number of band refinements.

    Small tables (or ``coarse_to_fine`` off) are solved whole. Large ones: guide paths (:func:`_guides`), then the
    full problem in the band around them; where the optimum touches the band's edge, the band is widened around it (its
    half-width doubled) and solved again. ``curves``: the pair's :class:`_Curves`, if already made.
    """
    n0, n1 = len(q0) - 1, len(q1) - 1
    curves = curves or _Curves.of(q0, q1, diagonal)
    full = np.zeros(n0 + 1, np.int64), np.full(n0 + 1, n1, np.int64)
    if not coarse_to_fine or (n0 + 1) * (n1 + 1) <= FULL_TABLE_CELLS or min(n0, n1) <= 4 * max_step:
        return (*_optimal_path(curves, max_step, *full, ends), 0)
    bands = [_band_around(t, phi, n0, n1, band, ends) for t, phi in _guides(q0, q1, diagonal, band, ends)]
    lower, upper = np.min([b[0] for b in bands], axis=0), np.max([b[1] for b in bands], axis=0)
    width = band
    for refinements in range(MAX_REFINEMENTS + 1):
        path_i, path_j = _optimal_path(curves, max_step, lower, upper, ends)
        whole = np.all(lower == 0) and np.all(upper == n1)
        if whole or not _touches_edge(path_i, path_j, lower, upper, n1):
            return path_i, path_j, refinements
        width *= 2
        wider = _band_around(path_i / n0, path_j / n1, n0, n1, width, ends)
        lower, upper = np.minimum(lower, wider[0]), np.maximum(upper, wider[1])
    return (*_optimal_path(curves, max_step, *full, ends), MAX_REFINEMENTS + 1)

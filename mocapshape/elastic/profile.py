"""The distance profile of a query along a long take: open-begin, open-end DP in linear memory.

For a query SRV q (M + 1 nodes on [0, 1]) and a take SRV p (N + 1 nodes on [0, 1]), the profile at take node e is

    P(e) = min over s <= e and over warps of the window [s / N, e / N] of || q - (p o phi) sqrt(phi') ||^2,

the squared elastic distance from the query, ends fixed, to the best window of the take that ends at node e
(docs/METHOD.md section 13: free start and free end on the take's axis). A window as a curve of its own has this
cost too (the SRV of an affine reparametrization onto [0, 1] is scaled so that the integrals agree), so the profile
prices each window as :func:`~mocapshape.elastic.elastic_distance` does with ``Ends.window``.

The DP runs with the take along the rows, streamed: row i needs only rows i - reach .. i (reach = the largest step),
so it keeps a ring of reach + 1 rows of costs and of start nodes (the take node each path started at), and the Gram
entries ``<p_r, W q_c>`` are made for one chunk of take rows at a time (one matrix product each). Memory is
O(reach M + chunk M + N) whatever the take's length: a 10-minute take at 30 Hz needs about 20 MB, where the full
table would need 18,000 x 121 cells of cost and choice.

Steps and costs are the elastic DP's (:mod:`.table`): slopes (a, b) with a, b <= ``max_step`` (a take intervals
for b query intervals), exact Simpson stencils of the node SRVs, and the flat steps (1, 0) (the query pauses: the
take's stretch costs ``int |p|^2``) and (0, 1) (the take pauses: ``int |q|^2``). Boundary conditions: every cell
(i, 0) starts a path at cost 0 (free start), row 0 holds only the query passed over from (0, 0), and P(e) is the
cost of the cell (e, M) (free end).

A free heading turns the take about the up axis by one angle per window. ``relax`` replaces each Gram entry by its
largest value over the turn, ``<v> + |<h>|`` (the part the turn leaves alone plus the modulus of the horizontal
part, read as complex numbers: ``max_g Re(e^{ig} z) = |z|``). Stencil weights are positive, so every step's cross
term is then at least its value at any one angle, and the relaxed profile is at most the profile at every angle:
with the full slope set it is a lower bound of the free-heading cost of every window ending at e. It is also a
heading-invariant comparison in its own right (each pair of nodes compared in its best heading), which is what the
search screens with.

Public names: distance_profile, PROFILE_CHUNK.
"""

import numpy as np

from ..jit import cached_njit
from ._kernel import _prefix_energy
from .table import _blas_threads, _stencil_terms

PROFILE_CHUNK = 512  # take rows whose Gram entries are made in one matrix product


@cached_njit
def _cross_terms(gram, gram_first, first_row, rows, steps, term_start, term_row, term_column, term_weight):
    """The stencil sums of every slope for the take rows first_row .. first_row + rows - 1, compiled: shape
    (slopes, rows * columns), entry (s, r * columns + j) the cross term ``sum_t w_t G[i - a + dk_t, j - b + dl_t]``
    of slope s = (a, b) ending at cell (first_row + r, j). Each term is one pass over the chunk with a fixed offset
    into the flattened Gram rows (entries with j < b, or i < a, read other cells and are never used)."""
    columns = gram.shape[1]
    flat = gram.ravel()
    cells = rows * columns
    cross = np.zeros((steps.shape[0], cells))
    base = (first_row - gram_first) * columns
    for s in range(steps.shape[0]):
        a, b = steps[s, 0], steps[s, 1]
        out = cross[s]
        for t in range(term_start[s], term_start[s + 1]):
            offset = base + (term_row[t] - a) * columns + term_column[t] - b
            weight = term_weight[t]
            low = max(0, -offset)
            high = min(cells, flat.shape[0] - offset)
            window = flat[low + offset : high + offset]
            part = out[low:high]
            for k in range(high - low):
                part[k] += weight * window[k]
    return cross


@cached_njit
def _profile_rows(
    cross, first_row, last_row, energy0, energy1, steps, scales, cost_ring, start_ring, profile, starts
):  # fmt: skip
    """Advance the DP over take rows first_row .. last_row - 1 with their cross terms (:func:`_cross_terms`),
    compiled; the rings hold rows i % (reach + 1) and are updated in place, as are ``profile`` and ``starts``.
    Within a cell the slopes are tried in order, then (1, 0), then (0, 1); a step replaces the best only when
    strictly cheaper."""
    columns = energy1.shape[0]
    ring = cost_ring.shape[0]
    slope_count = steps.shape[0]
    best = np.empty(columns)
    origin = np.empty(columns, np.int64)
    for i in range(first_row, last_row):
        here = i % ring
        row_cross = (i - first_row) * columns
        best[0] = 0.0  # (i, 0): a path starts here
        origin[0] = i
        for j in range(1, columns):
            best[j] = np.inf
            origin[j] = -1
        if i == 0:  # row 0: the query passed over while the take stays at its first node
            for j in range(1, columns):
                best[j] = best[j - 1] + energy1[j] - energy1[j - 1]
                origin[j] = 0
        else:
            for s in range(slope_count):
                a, b = steps[s, 0], steps[s, 1]
                if i < a:
                    continue
                before = (i - a) % ring
                e0, scale = energy0[i] - energy0[i - a], scales[s]
                previous, previous_start = cost_ring[before], start_ring[before]
                terms = cross[s, row_cross : row_cross + columns]
                for j in range(b, columns):
                    total = previous[j - b] + e0 + energy1[j] - energy1[j - b] - scale * terms[j]
                    if total < best[j]:
                        best[j] = total
                        origin[j] = previous_start[j - b]
            before = (i - 1) % ring  # (1, 0): the query pauses while the take moves on
            e0 = energy0[i] - energy0[i - 1]
            previous, previous_start = cost_ring[before], start_ring[before]
            for j in range(1, columns):
                total = previous[j] + e0
                if total < best[j]:
                    best[j] = total
                    origin[j] = previous_start[j]
            for j in range(1, columns):  # (0, 1): the take pauses while the query moves on
                total = best[j - 1] + energy1[j] - energy1[j - 1]
                if total < best[j]:
                    best[j] = total
                    origin[j] = origin[j - 1]
        for j in range(columns):
            cost_ring[here, j] = best[j]
            start_ring[here, j] = origin[j]
        profile[i] = best[columns - 1]
        starts[i] = origin[columns - 1]


def _gram_maker(
    take: np.ndarray, diagonal: np.ndarray, query: np.ndarray, planes: tuple[np.ndarray, np.ndarray] | None
):
    """A function of (first, last) giving the Gram entries ``<take_r, W query_c>`` of take rows first .. last - 1,
    or with ``planes`` (the horizontal coordinate pairs) their largest value over a turn about the up axis,
    ``<v> + |<h>|``: three matrix products a chunk, on the chunk's rows only (no copy of the whole take)."""
    if planes is None:
        query_t = np.ascontiguousarray(query.T)
        return lambda first, last: (take[first:last] * diagonal) @ query_t
    first_axis, second_axis = planes
    still = np.ones(query.shape[1], bool)
    still[first_axis], still[second_axis] = False, False
    query_v = np.ascontiguousarray(query[:, still].T)
    both = np.vstack([query[:, first_axis].T, query[:, second_axis].T])  # [x1; y1]

    def gram(first: int, last: int) -> np.ndarray:
        rows = take[first:last] * diagonal
        x0, y0 = rows[:, first_axis], rows[:, second_axis]
        along = np.hstack([x0, y0]) @ both  # x0 x1 + y0 y1
        across = np.hstack([y0, -x0]) @ both  # y0 x1 - x0 y1
        return rows[:, still] @ query_v + np.hypot(along, across)

    return gram


def distance_profile(
    query: np.ndarray,
    take: np.ndarray,
    diagonal: np.ndarray,
    *,
    max_step: int = 3,
    relax: tuple[np.ndarray, np.ndarray] | None = None,
    chunk: int = PROFILE_CHUNK,
) -> tuple[np.ndarray, np.ndarray]:
    """The profile P(e) of ``query`` along ``take`` (see the module docstring) and each window's start node.

    Parameters
    ----------
    query, take, diagonal : ndarray, shapes (M + 1, d), (N + 1, d) and (d,)
        The query's and the take's node SRVs on [0, 1] (linear between nodes) in one configuration space, and its
        inner product.
    max_step : int
        Slopes (a, b) with a, b <= max_step, besides the flat steps.
    relax : (ndarray, ndarray), optional
        The horizontal coordinate pairs (:meth:`~mocapshape.geometry.heading.Heading.planes`): price each Gram
        entry at its best turn about the up axis (a lower bound over the heading; see the module docstring).
    chunk : int
        Take rows per Gram product.

    Returns
    -------
    profile : ndarray, shape (N + 1,)
        P(e), the least squared cost of a window ending at node e (window [s, e] of the take's nodes).
    starts : ndarray of int, shape (N + 1,)
        The start node s of that window.
    """
    query, take = np.ascontiguousarray(query, float), np.ascontiguousarray(take, float)
    diagonal = np.asarray(diagonal, float)
    n0, n1 = len(take) - 1, len(query) - 1
    if n0 < 1 or n1 < 1:
        raise ValueError("a query and a take of at least two nodes each")
    steps, term_start, term_row, term_column, term_weight = _stencil_terms(max_step)
    reach = int(steps.max())
    scales = np.array([2.0 * np.sqrt(b * n0 / (a * n1)) * a / n0 for a, b in steps])
    energy0, energy1 = _prefix_energy(take, diagonal), _prefix_energy(query, diagonal)
    cost_ring = np.full((reach + 1, n1 + 1), np.inf)
    start_ring = np.full((reach + 1, n1 + 1), -1, np.int64)
    profile, starts = np.empty(n0 + 1), np.empty(n0 + 1, np.int64)
    gram_rows = _gram_maker(take, diagonal, query, relax)
    for first in range(0, n0 + 1, chunk):
        last = min(first + chunk, n0 + 1)
        gram_first = max(first - reach, 0)
        with _blas_threads().limit(limits=1, user_api="blas"):
            gram = np.ascontiguousarray(gram_rows(gram_first, last))
        cross = _cross_terms(
            gram, gram_first, first, last - first, steps, term_start, term_row, term_column, term_weight
        )
        _profile_rows(cross, first, last, energy0, energy1, steps, scales, cost_ring, start_ring, profile, starts)
    return profile, starts

"""The compiled dynamic program: prefix energies, the Gram band, the DP table in a band, its backtrack, coarsening.

This is the one module of the package that is long on purpose. The DP's inner loop (:func:`_dp_kernel`) spends its
time adding weighted Gram entries to the cross terms of every cell, and numba only turns that into tight vector code
when each pass is written out: :func:`_add_terms` is unrolled by hand for 12, 10, 8, 6, 4, 2 and 1 terms a pass
(about 5 % faster on the 500-node table than any uniform pass size), with each sum spelled in the order a plain loop
would add it, so that the tables equal plain reference loops bit for bit (tests/elastic/test_elastic_kernel.py). A
loop over the terms, or a helper per pass size, either changes that order or loses the registers, so the repetition
stays.

Boundary conditions (:class:`mocapshape.elastic.Ends`) enter as start cells at cost 0 (:func:`_dp_kernel`) and as the
cell a path is traced back from (:func:`_trace`); with fixed ends the only start is (0, 0) and the end (N0, N1).
"""

import numpy as np

from ..jit import cached_njit


@cached_njit
def _prefix_energy(q, diagonal):
    """``E[k] = int_0^{t_k} |q|^2`` of node values q (N + 1, d), shape (N + 1,): on an interval of length h,
    ``h / 3 (|Q_k|^2 + <Q_k, Q_k+1> + |Q_k+1|^2)``, exactly, compiled. Each weighted product is summed over the
    coordinates in order and the intervals are accumulated from the start."""
    nodes, dimension = q.shape
    squares = np.empty(nodes)
    for r in range(nodes):
        total = 0.0
        for k in range(dimension):
            total += q[r, k] * diagonal[k] * q[r, k]
        squares[r] = total
    energy = np.empty(nodes)
    energy[0] = 0.0
    accumulated = 0.0
    for r in range(nodes - 1):
        product = 0.0
        for k in range(dimension):
            product += q[r, k] * diagonal[k] * q[r + 1, k]
        accumulated += (squares[r] + product + squares[r + 1]) / (3 * (nodes - 1))
        energy[r + 1] = accumulated
    return energy


@cached_njit
def _gram_columns(lower, upper, reach, n1):
    """For each node row r of q0, the columns first[r]..last[r] of the Gram matrix that the band's stencils read:
    row r is read by steps ending at rows r .. r + reach, at columns down to ``reach`` before their band."""
    rows = lower.shape[0]
    first = np.empty(rows, np.int64)
    last = np.empty(rows, np.int64)
    for r in range(rows):
        low, high = lower[r], upper[r]
        for ahead in range(r + 1, min(r + reach, rows - 1) + 1):
            low, high = min(low, lower[ahead]), max(high, upper[ahead])
        first[r] = min(max(low - reach, 0), n1)
        last[r] = min(max(high, 0), n1)
    return first, last


@cached_njit
def _gram_band(q0w, q1t, first, last):
    """Entries ``<Q0_r, Q1_c>`` (q0w = Q0 W, q1t = Q1^T) for columns first[r]..last[r] of each node row r, at
    gram[r, c - first[r]]; shape (N0 + 1, max width).

    Each entry is the sum over coordinates k = 0, 1, ... in order from 0.0, as in a plain dot product; the
    coordinates are taken four at a time over the row's columns (vectorized), which keeps that order.
    """
    rows, dimension = q0w.shape
    width = 1
    for r in range(rows):
        width = max(width, last[r] - first[r] + 1)
    gram = np.zeros((rows, width))
    for r in range(rows):
        count = last[r] - first[r] + 1
        out = gram[r, :count]
        k = 0
        while k + 4 <= dimension:
            x0, x1, x2, x3 = q0w[r, k], q0w[r, k + 1], q0w[r, k + 2], q0w[r, k + 3]
            y0 = q1t[k, first[r] : first[r] + count]
            y1 = q1t[k + 1, first[r] : first[r] + count]
            y2 = q1t[k + 2, first[r] : first[r] + count]
            y3 = q1t[k + 3, first[r] : first[r] + count]
            for c in range(count):
                out[c] = (((out[c] + x0 * y0[c]) + x1 * y1[c]) + x2 * y2[c]) + x3 * y3[c]
            k += 4
        while k < dimension:
            x0 = q0w[r, k]
            y0 = q1t[k, first[r] : first[r] + count]
            for c in range(count):
                out[c] = out[c] + x0 * y0[c]
            k += 1
    return gram


CHUNK_LANES = 2048  # lanes (cells plus margins) of the rows whose cross terms the kernel computes at once


@cached_njit
def _add_terms(out, windows, offsets, weights, t, count, lanes, fresh):
    """``out[L] = (out[L], or 0 when fresh) + weights[t] windows[offsets[t] + L] + ...`` for L < lanes, with the
    ``count`` (an even number up to 12, or 1) terms from t added one after another in that order, in one pass over
    the lanes. Up to twelve at once (their weights and window pointers still fit in registers), so that a stencil
    of n terms takes ceil(n / 12) passes over ``out``: the kernel took about 5 % less time on the full 500-node
    table than with passes of 8, 4, 2 or 1 terms."""
    if count == 12:
        w0, w1, w2, w3 = weights[t], weights[t + 1], weights[t + 2], weights[t + 3]
        w4, w5, w6, w7 = weights[t + 4], weights[t + 5], weights[t + 6], weights[t + 7]
        w8, w9, w10, w11 = weights[t + 8], weights[t + 9], weights[t + 10], weights[t + 11]
        e0, e1, e2, e3 = (
            windows[offsets[t] :],
            windows[offsets[t + 1] :],
            windows[offsets[t + 2] :],
            windows[offsets[t + 3] :],
        )
        e4, e5, e6, e7 = (
            windows[offsets[t + 4] :],
            windows[offsets[t + 5] :],
            windows[offsets[t + 6] :],
            windows[offsets[t + 7] :],
        )
        e8, e9, e10, e11 = (
            windows[offsets[t + 8] :],
            windows[offsets[t + 9] :],
            windows[offsets[t + 10] :],
            windows[offsets[t + 11] :],
        )
        if fresh:  # a sum without parentheses is added from the left, term by term
            for k in range(lanes):
                out[k] = (
                    0.0
                    + w0 * e0[k]
                    + w1 * e1[k]
                    + w2 * e2[k]
                    + w3 * e3[k]
                    + w4 * e4[k]
                    + w5 * e5[k]
                    + w6 * e6[k]
                    + w7 * e7[k]
                    + w8 * e8[k]
                    + w9 * e9[k]
                    + w10 * e10[k]
                    + w11 * e11[k]
                )
        else:
            for k in range(lanes):
                out[k] = (
                    out[k]
                    + w0 * e0[k]
                    + w1 * e1[k]
                    + w2 * e2[k]
                    + w3 * e3[k]
                    + w4 * e4[k]
                    + w5 * e5[k]
                    + w6 * e6[k]
                    + w7 * e7[k]
                    + w8 * e8[k]
                    + w9 * e9[k]
                    + w10 * e10[k]
                    + w11 * e11[k]
                )
    elif count == 10:
        w0, w1, w2, w3 = weights[t], weights[t + 1], weights[t + 2], weights[t + 3]
        w4, w5, w6, w7 = weights[t + 4], weights[t + 5], weights[t + 6], weights[t + 7]
        w8, w9 = weights[t + 8], weights[t + 9]
        e0, e1, e2, e3 = (
            windows[offsets[t] :],
            windows[offsets[t + 1] :],
            windows[offsets[t + 2] :],
            windows[offsets[t + 3] :],
        )
        e4, e5, e6, e7 = (
            windows[offsets[t + 4] :],
            windows[offsets[t + 5] :],
            windows[offsets[t + 6] :],
            windows[offsets[t + 7] :],
        )
        e8, e9 = (
            windows[offsets[t + 8] :],
            windows[offsets[t + 9] :],
        )
        if fresh:
            for k in range(lanes):
                out[k] = (
                    0.0
                    + w0 * e0[k]
                    + w1 * e1[k]
                    + w2 * e2[k]
                    + w3 * e3[k]
                    + w4 * e4[k]
                    + w5 * e5[k]
                    + w6 * e6[k]
                    + w7 * e7[k]
                    + w8 * e8[k]
                    + w9 * e9[k]
                )
        else:
            for k in range(lanes):
                out[k] = (
                    out[k]
                    + w0 * e0[k]
                    + w1 * e1[k]
                    + w2 * e2[k]
                    + w3 * e3[k]
                    + w4 * e4[k]
                    + w5 * e5[k]
                    + w6 * e6[k]
                    + w7 * e7[k]
                    + w8 * e8[k]
                    + w9 * e9[k]
                )
    elif count == 8:
        w0, w1, w2, w3 = weights[t], weights[t + 1], weights[t + 2], weights[t + 3]
        w4, w5, w6, w7 = weights[t + 4], weights[t + 5], weights[t + 6], weights[t + 7]
        e0, e1, e2, e3 = (
            windows[offsets[t] :],
            windows[offsets[t + 1] :],
            windows[offsets[t + 2] :],
            windows[offsets[t + 3] :],
        )
        e4, e5, e6, e7 = (
            windows[offsets[t + 4] :],
            windows[offsets[t + 5] :],
            windows[offsets[t + 6] :],
            windows[offsets[t + 7] :],
        )
        if fresh:
            for k in range(lanes):
                out[k] = (
                    ((((((0.0 + w0 * e0[k]) + w1 * e1[k]) + w2 * e2[k]) + w3 * e3[k]) + w4 * e4[k]) + w5 * e5[k])
                    + w6 * e6[k]
                ) + w7 * e7[k]
        else:
            for k in range(lanes):
                out[k] = (
                    ((((((out[k] + w0 * e0[k]) + w1 * e1[k]) + w2 * e2[k]) + w3 * e3[k]) + w4 * e4[k]) + w5 * e5[k])
                    + w6 * e6[k]
                ) + w7 * e7[k]
    elif count == 6:
        w0, w1, w2, w3 = weights[t], weights[t + 1], weights[t + 2], weights[t + 3]
        w4, w5 = weights[t + 4], weights[t + 5]
        e0, e1, e2, e3 = (
            windows[offsets[t] :],
            windows[offsets[t + 1] :],
            windows[offsets[t + 2] :],
            windows[offsets[t + 3] :],
        )
        e4, e5 = (
            windows[offsets[t + 4] :],
            windows[offsets[t + 5] :],
        )
        if fresh:
            for k in range(lanes):
                out[k] = 0.0 + w0 * e0[k] + w1 * e1[k] + w2 * e2[k] + w3 * e3[k] + w4 * e4[k] + w5 * e5[k]
        else:
            for k in range(lanes):
                out[k] = out[k] + w0 * e0[k] + w1 * e1[k] + w2 * e2[k] + w3 * e3[k] + w4 * e4[k] + w5 * e5[k]
    elif count == 4:
        w0, w1, w2, w3 = weights[t], weights[t + 1], weights[t + 2], weights[t + 3]
        e0, e1, e2, e3 = (
            windows[offsets[t] :],
            windows[offsets[t + 1] :],
            windows[offsets[t + 2] :],
            windows[offsets[t + 3] :],
        )
        if fresh:
            for k in range(lanes):
                out[k] = (((0.0 + w0 * e0[k]) + w1 * e1[k]) + w2 * e2[k]) + w3 * e3[k]
        else:
            for k in range(lanes):
                out[k] = (((out[k] + w0 * e0[k]) + w1 * e1[k]) + w2 * e2[k]) + w3 * e3[k]
    elif count == 2:
        w0, w1 = weights[t], weights[t + 1]
        e0, e1 = windows[offsets[t] :], windows[offsets[t + 1] :]
        if fresh:
            for k in range(lanes):
                out[k] = (0.0 + w0 * e0[k]) + w1 * e1[k]
        else:
            for k in range(lanes):
                out[k] = (out[k] + w0 * e0[k]) + w1 * e1[k]
    else:
        w0 = weights[t]
        e0 = windows[offsets[t] :]
        if fresh:
            for k in range(lanes):
                out[k] = 0.0 + w0 * e0[k]
        else:
            for k in range(lanes):
                out[k] = out[k] + w0 * e0[k]


@cached_njit
def _fill_windows(windows, plane, gram, gram_first, lower, first_row, window_start, rows, reach):
    """Gram rows laid out along the band rows first_row .. first_row + rows - 1: plane d (d = 0..reach), window of
    row i (lanes window_start[i - first_row] + k) holds ``G[i - d, lower[i] - reach + k]``, 0 outside the Gram
    band. A stencil term of slope (a, b) then reads plane a - row at one fixed lane offset for every cell."""
    for d in range(reach + 1):
        for row in range(rows):
            i = first_row + row
            begin, end = d * plane + window_start[row], d * plane + window_start[row + 1]
            r = i - d
            column0 = lower[i] - reach  # the window's first column
            low, high = column0, column0 + end - begin - 1  # the columns held, clipped to the Gram band's
            if r >= 0:
                low, high = max(low, gram_first[r]), min(high, gram_first[r] + gram.shape[1] - 1)
            if r < 0 or low > high:
                windows[begin:end] = 0.0
                continue
            windows[begin : begin + low - column0] = 0.0
            windows[begin + low - column0 : begin + high - column0 + 1] = gram[
                r, low - gram_first[r] : high - gram_first[r] + 1
            ]
            windows[begin + high - column0 + 1 : end] = 0.0


@cached_njit
def _dp_kernel(
    gram,
    gram_first,
    energy0,
    energy1,
    steps,
    term_start,
    term_row,
    term_column,
    term_weight,
    lower,
    upper,
    chunk_lanes,
    start_free0=False,
    start_free1=False,
):
    """The DP table inside the band lower[i] <= j <= upper[i], compiled.

    cost[i, j - lower[i]] is the least cost of a path from a start cell to (i, j); choice holds its last step: s < S
    is slope s, S the flat step (1, 0), S + 1 the step (0, 1), and -1 marks a start cell (or a cell no path reaches).
    The start cells: (0, 0); with ``start_free1`` (phi(0) free) every cell of row 0, with ``start_free0`` (the first
    curve's start free) every cell of column 0, each at cost 0. Row by row (a row depends on earlier rows and, through
    (0, 1), on itself from left to right); within a row, slope by slope in order, a step's cost is
    ``cost[pi, pj] + E0 + E1 - scale * cross`` and replaces the best so far only when strictly lower.

    The cross terms do not depend on the table, so they are computed ahead for chunks of rows: the Gram rows are
    copied into windows along the band rows (:func:`_fill_windows`), which makes every stencil term one fixed
    offset for all cells of a chunk, so each pass runs over all of the chunk's lanes (:func:`_add_terms`). Each
    cross term is the sum of its stencil's terms in stencil order from 0.0, as a plain loop would add them.
    O(cells * stencil terms).
    """
    n0, n1 = energy0.shape[0] - 1, energy1.shape[0] - 1
    slope_count = steps.shape[0]
    reach = 1
    for s in range(slope_count):
        reach = max(reach, steps[s, 0], steps[s, 1])
    width = 1
    for i in range(n0 + 1):
        width = max(width, upper[i] - lower[i] + 1)
    cost = np.full((n0 + 1, width), np.inf)
    choice = np.full((n0 + 1, width), -1, dtype=np.int16)
    if start_free1:  # every cell of row 0 starts a path
        for k in range(upper[0] - lower[0] + 1):
            cost[0, k] = 0.0
    else:
        cost[0, 0] = 0.0
        for k in range(1, upper[0] + 1):  # row 0 (lower[0] == 0): passing over the start of q1
            cost[0, k] = cost[0, k - 1] + energy1[k] - energy1[k - 1]
            choice[0, k] = slope_count + 1
    scales = np.empty(slope_count)
    for s in range(slope_count):
        a, b = steps[s, 0], steps[s, 1]
        scales[s] = 2.0 * np.sqrt(b * n0 / (a * n1)) * a / n0
    plane = max(chunk_lanes, width + reach) + reach + 1
    windows = np.empty((reach + 1) * plane)
    cross = np.empty((slope_count, plane))
    window_start = np.empty(n0 + 2, np.int64)
    offsets = np.empty(term_row.shape[0], np.int64)
    best = np.empty(width)
    first_row = 1
    while first_row <= n0:
        rows, lanes = 0, 0  # the chunk: rows first_row .. first_row + rows - 1, a window of width + reach each
        while first_row + rows <= n0:
            span = upper[first_row + rows] - lower[first_row + rows] + 1 + reach
            if rows > 0 and lanes + span > chunk_lanes:
                break
            window_start[rows] = lanes
            lanes += span
            rows += 1
        window_start[rows] = lanes
        _fill_windows(windows, plane, gram, gram_first, lower, first_row, window_start, rows, reach)
        for s in range(slope_count):
            a, b = steps[s, 0], steps[s, 1]
            t, last = term_start[s], term_start[s + 1]
            for term in range(t, last):
                offsets[term] = (a - term_row[term]) * plane + reach - b + term_column[term]
            while t < last:
                count = min(last - t, 12)
                count -= count % 2 if count > 1 else 0  # even, or 1
                _add_terms(cross[s], windows, offsets, term_weight, t, count, lanes, t == term_start[s])
                t += count
        for i in range(first_row, first_row + rows):
            low, high = lower[i], upper[i]
            best[:] = np.inf
            if start_free0 and low == 0:  # (i, 0) starts a path; only (1, 0) reaches it, never below cost 0
                best[0] = 0.0
            row_choice = choice[i]
            window = window_start[i - first_row]
            for s in range(slope_count):
                a, b = steps[s, 0], steps[s, 1]
                pi = i - a
                if pi < 0:
                    continue
                j_low = max(low, lower[pi] + b)
                j_high = min(high, upper[pi] + b)
                if j_low > j_high:
                    continue
                count = j_high - j_low + 1
                accumulated = cross[s, window + j_low - low : window + j_low - low + count]
                scale = scales[s]
                e0 = energy0[i] - energy0[pi]
                offset = j_low - b - lower[pi]
                previous = cost[pi, offset : offset + count]
                ends, starts = energy1[j_low : j_low + count], energy1[j_low - b : j_low - b + count]
                target = best[j_low - low : j_low - low + count]
                picks = row_choice[j_low - low : j_low - low + count]
                for k in range(count):
                    total = previous[k] + e0 + ends[k] - starts[k] - scale * accumulated[k]
                    if total < target[k]:
                        target[k] = total
                        picks[k] = s
            pi = i - 1  # the flat step (1, 0): q1 pauses while q0 moves on
            e0 = energy0[i] - energy0[pi]
            for j in range(max(low, lower[pi]), min(high, upper[pi]) + 1):
                total = cost[pi, j - lower[pi]] + e0
                if total < best[j - low]:
                    best[j - low] = total
                    row_choice[j - low] = slope_count
            for k in range(1, high - low + 1):  # the step (0, 1): a stretch of q1 passed over
                total = best[k - 1] + energy1[low + k] - energy1[low + k - 1]
                if total < best[k]:
                    best[k] = total
                    row_choice[k] = slope_count + 1
            for k in range(high - low + 1):
                cost[i, k] = best[k]
        first_row += rows
    return cost, choice


@cached_njit
def _backtrack(choice, lower, steps):
    """Grid points (i, j) of the optimal path to the table's last cell (N0, N1), from where it starts."""
    i = choice.shape[0] - 1
    j = lower[i] + choice.shape[1] - 1
    while j - lower[i] >= choice.shape[1] or choice[i, j - lower[i]] < 0:  # N1 is the last cell of row N0
        j -= 1
    return _trace(choice, lower, steps, i, j)


@cached_njit
def _trace(choice, lower, steps, i, j):
    """Grid points (i, j) of the optimal path to the cell (i, j), from its start cell (the first without a step)."""
    path_i = np.empty(i + j + 1, np.int64)
    path_j = np.empty(i + j + 1, np.int64)
    count = 0
    path_i[0], path_j[0] = i, j
    while choice[i, j - lower[i]] >= 0:
        s = choice[i, j - lower[i]]
        i, j = i - steps[s, 0], j - steps[s, 1]
        count += 1
        path_i[count], path_j[count] = i, j
    return path_i[count::-1].copy(), path_j[count::-1].copy()


@cached_njit
def _coarsen(q):
    """Node values (ceil(N / 2) + 1, d) of the piecewise-linear q (N + 1, d) at half as many evenly spaced nodes,
    compiled: node m sits at position m N / M (node units) in the interval k with fraction f, ``(1 - f) Q[k] + f
    Q[k + 1]``."""
    n = q.shape[0] - 1
    coarse = (n + 1) // 2
    spacing = n / coarse
    half = np.empty((coarse + 1, q.shape[1]))
    for m in range(coarse + 1):
        position = m * spacing
        node = min(max(int(np.floor(position)), 0), max(n - 1, 0))
        fraction = position - node
        for k in range(q.shape[1]):
            half[m, k] = (1 - fraction) * q[node, k] + fraction * q[node + 1, k]
    return half

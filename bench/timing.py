"""The one timing helper of the benchmarks (imported by the scripts beside it)."""

import time


def best_of(repeats, function, *args):
    """Call ``function(*args)`` ``repeats`` times: (the least wall time in seconds, the last result, all times)."""
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function(*args)
        times.append(time.perf_counter() - start)
    return min(times), result, times

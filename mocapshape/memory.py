"""The memory budget: large arrays are estimated before they are made, and work over the budget is refused.

The budget is ``set_memory_budget`` (the command line's ``--max-memory``), else the ``MOCAPSHAPE_MAX_MEMORY``
environment variable, else half of the memory this process may use: the least of physical RAM, a cgroup limit
(``memory.max``, containers) and the address-space limit (``ulimit -v``). Sizes are bytes or a number with a unit,
``512M``, ``4G``, ``1.5GiB`` (K, M, G, T: powers of 1024).

Estimates are of the large arrays an operation makes, frames x joints x bytes per joint and frame (measured on the
fixtures, rounded up): resampling (``RESAMPLE_BYTES``), blends (``BLEND_BYTES``), the analysis curves
(``CURVE_BYTES`` per factor), renders (one byte per pixel per GIF frame held, plus the positions), the DP tables
(``DP_CELL_BYTES`` per cell: cost, choice and Gram entry) and batch matrices (``BATCH_BYTES`` per pair of motions:
three N x N matrices and the JSON report). Over the budget is :class:`~mocapshape.errors.MemoryBudgetError`, exit 2
when an option (an argument) asked for the size, 65 when the input did.

Public names: check_memory, memory_budget, set_memory_budget, parse_size, MEMORY_ENV and the byte constants.
"""

import contextlib
import os
import re

from .errors import ArgumentError, MemoryBudgetError

MEMORY_ENV = "MOCAPSHAPE_MAX_MEMORY"
RESAMPLE_BYTES = 512  # per joint and new frame of a resampled motion (rotations, quaternions, Euler angles)
BLEND_BYTES = 1024  # per joint and frame of a blend (both inputs on its frames, the SRVs, footplants)
CURVE_BYTES = 512  # per factor and frame of an analysis curve (group elements, logs, the filter's taps)
DP_CELL_BYTES = 18  # per cell of a DP table: float64 cost, int16 choice, float64 Gram entry
BATCH_BYTES = 84  # per pair (i, j) of a batch of N motions: three N x N float64 matrices and the JSON report

_UNITS = {"": 1, "K": 1 << 10, "M": 1 << 20, "G": 1 << 30, "T": 1 << 40}
_SIZE = re.compile(r"(\d+(?:\.\d*)?|\.\d+)\s*([KMGT]?)(?:I?B)?", re.ASCII | re.IGNORECASE)
_budget: int | None = None


def parse_size(text: str) -> int:
    """Bytes of a size such as ``4G``, ``512M``, ``1.5GiB`` or ``1000000`` (ASCII; K, M, G, T are powers of
    1024); ValueError for anything else, or a size of 0."""
    match = _SIZE.fullmatch(str(text).strip())
    if not match:
        raise ValueError(f"{text!r} is not a size like 4G, 512M or 1000000 (bytes)")
    size = int(float(match.group(1)) * _UNITS[match.group(2).upper()])
    if size <= 0:
        raise ValueError(f"{text!r}: a memory budget must be more than 0 bytes")
    return size


def set_memory_budget(size: int | None) -> None:
    """Set the budget in bytes for this process (None: the environment variable or the default again)."""
    global _budget
    _budget = size


def usable_memory() -> int | None:
    """The memory this process may use: the least of physical RAM, the cgroup limit and ``ulimit -v`` (None when
    none of them can be read)."""
    limits = []
    with contextlib.suppress(ValueError, OSError, AttributeError):
        limits.append(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    with contextlib.suppress(OSError):
        with open("/sys/fs/cgroup/memory.max") as stream:
            text = stream.read().strip()
        if text.isdigit():
            limits.append(int(text))
    with contextlib.suppress(ImportError, ValueError, OSError):
        import resource

        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        if soft != resource.RLIM_INFINITY:
            limits.append(soft)
    return min(limits) if limits else None


def memory_budget() -> int:
    """The budget in bytes (see the module docstring); ArgumentError (exit 2) for a bad environment variable."""
    if _budget is not None:
        return _budget
    text = os.environ.get(MEMORY_ENV, "").strip()
    if text:
        try:
            return parse_size(text)
        except ValueError as error:
            raise ArgumentError(f"{MEMORY_ENV}: {error}") from None
    usable = usable_memory()
    return usable // 2 if usable else 4 << 30


def _gib(size: float) -> str:
    return f"{size / (1 << 30):.3g} GiB" if size >= 1 << 30 else f"{size / (1 << 20):.3g} MiB"


def check_memory(size: float, what: str, *, by_option: bool) -> None:
    """Refuse (:class:`~mocapshape.errors.MemoryBudgetError`) work whose large arrays would need ``size`` bytes,
    more than the budget: exit 2 when an option or argument (``by_option``) asked for that size, else 65."""
    budget = memory_budget()
    if not size <= budget:
        cause = "an option asked for it" if by_option else "the input makes it that large"
        raise MemoryBudgetError(
            f"{what} would need about {_gib(size)} of memory, more than the budget of {_gib(budget)} ({cause}; "
            f"--max-memory or {MEMORY_ENV} sets the budget)",
            2 if by_option else 65,
        )

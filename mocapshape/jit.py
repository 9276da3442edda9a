"""numba's ``njit`` with an on-disk cache where numba finds a writable place for one, and without it elsewhere.

numba looks for a cache folder beside the source (``__pycache__``), then in the user's cache folder (or
``NUMBA_CACHE_DIR``); where none is writable (a read-only install and HOME, as in containers and shared installs),
``njit(cache=True)`` raises at import. Then the kernels are compiled in each process instead, silently.

Public names: cached_njit.
"""

from collections.abc import Callable
from typing import TYPE_CHECKING, TypeVar

from numba import njit

if TYPE_CHECKING:
    from numba.core.dispatcher import Dispatcher

F = TypeVar("F", bound=Callable)


def cached_njit(function: F) -> "Dispatcher[F]":
    """``njit(cache=True)(function)``, or ``njit(function)`` where numba has no writable cache folder."""
    try:
        return njit(cache=True)(function)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available for file ..."
        return njit(function)

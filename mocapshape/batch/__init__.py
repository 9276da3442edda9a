"""Batch distance reports over motion libraries, split by job.

- :mod:`.inputs`: files, folders, globs, list files and labels;
- :mod:`.preparation`: every input read, matched to one skeleton and transformed once;
- :mod:`.cache`: prepared SRVs on disk;
- :mod:`.backends`: in-process, worker processes, Dask;
- :mod:`.pairlog`: the JSON Lines log and resume;
- :mod:`.classification`: leave-one-out 1-NN and neighbour lists;
- :mod:`.matrix`: :func:`distance_matrix` and its :class:`DistanceMatrix` (reports as JSON and CSV);
- :mod:`.search`: exact k-nearest-neighbour search by lower bounds;
- :mod:`.nearest`: :func:`nearest` and its :class:`Neighbours`, without the full matrix.
"""

from .classification import nearest_lists, nearest_neighbour_summary
from .inputs import BatchInputError, Entry, collect_inputs
from .matrix import DistanceMatrix, distance_matrix
from .nearest import Neighbours, nearest

__all__ = [
    "BatchInputError",
    "DistanceMatrix",
    "Entry",
    "Neighbours",
    "collect_inputs",
    "distance_matrix",
    "nearest",
    "nearest_lists",
    "nearest_neighbour_summary",
]

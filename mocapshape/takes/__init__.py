"""Long takes: their cycles, and elastic search for a clip inside them (docs/METHOD.md sections 16 and 17).

:mod:`.cycles` finds gait cycles (footstrike to footstrike) or repetitions (by elastic self-similarity);
:mod:`.engine` finds the K best non-overlapping windows of takes for a query under the metric of ``distance``,
screening each take with the open-ended distance profile (:mod:`mocapshape.elastic.profile`) and solving the
candidates exactly (:mod:`.refine`), pruned by a lower bound that keeps the result; :mod:`.matches` holds the
results.

Public names: search, Match, Matches, cycles, Cycle, Cycles.
"""

from .cycles import Cycle, Cycles, cycles
from .engine import search
from .matches import Match, Matches

__all__ = ["Cycle", "Cycles", "Match", "Matches", "cycles", "search"]

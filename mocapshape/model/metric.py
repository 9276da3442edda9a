"""The :class:`Metric`: everything that decides how two motions are compared, in one frozen object.

A metric is the geometry a motion is a curve in (joint rotations, or bone directions), the analysis curve it is
read through (filter and rate), the inner product on the algebra (which joints count, with which weights, how the
root path weighs against rotations), whether the heading is compared, and how the optimal time warp is searched.
It is serialized canonically (:meth:`Metric.to_json`: sorted keys, no spaces); caches and resumable logs are keyed
by that text and the package version, so any change of the metric invalidates them.

Public names: Metric, read_joint_weights, GEOMETRIES, HEADINGS.
"""

import csv
import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from ..elastic import BAND
from ..errors import ArgumentError, InputNotFoundError, MotionDataError, listed, located
from ..limits import MIN_FRAME_TIME

GEOMETRIES = ("directions", "rotations")
HEADINGS = ("fixed", "free")


@dataclass(frozen=True)
class Metric:
    """How motions are compared. Frozen; build a changed copy with ``dataclasses.replace``.

    Attributes
    ----------
    geometry : {"directions", "rotations"}, default "directions"
        The configuration space. "directions": the world direction of every bone, a curve in (S^2)^B, plus the
        root path in R^3 (the seed's homogeneous-manifold case); "rotations": every joint's local rotation in
        SO(3)^J plus the translation of joints with position channels (the Lie-group case).
    heading : {"free", "fixed"}, default "free"
        "free" minimizes the distance over a rotation of the second motion about the up axis (and, which the SRV
        ignores anyway, a horizontal shift), so motions captured facing different ways compare as equal; "fixed"
        compares them as captured.
    analysis_rate : float, default 60
        Distances and warps are computed on each motion resampled to this many frames per second (Hz); 0 keeps
        each file's own frames. 60 Hz is ten times the cutoff, so the SRV, linear between frames, follows the
        filtered motion closely (a retimed copy of a walk comes out at 4 % of its unaligned distance, against 5-6 %
        at 30 Hz).
    cutoff : float, default 6
        Low-pass cutoff (Hz, the -3 dB point of a Gaussian on the group), the usual cutoff for filtering gait
        kinematics in biomechanics: human motion content is mostly below 6-10 Hz, capture jitter above. 0 turns
        the filter off.
    joint_weights : tuple of (str, float), default ()
        Inner-product weight of named joints' factors (a joint's rotation, or the bones it moves: those from it
        to its children); a dict is accepted and stored sorted by name. Others weigh 1, so a rotation or a bone
        turning at one radian per unit parameter has unit norm.
    joints : tuple of str or None, default None
        Compare only these joints; None compares all.
    exclude : tuple of str, default ()
        Leave these joints out (weight 0).
    translation_weight : float, default 1
        Weight of the translation factors (the root path, and joints with position channels), which are measured
        in body heights of each motion (:meth:`Motion.body_height`): moving one body height counts like turning one
        radian. 0 ignores root paths.
    align : bool, default True
        Minimize over time warps (the elastic distance d_S); False gives the parametrized distance d_P.
    max_step : int, default 7
        Warp steps (a, b) with gcd(a, b) = 1 and a, b <= max_step; 7 gives 35 slopes.
    coarse_to_fine : bool, default True
        Solve large dynamic-programming tables coarse-to-fine in a band; False always solves the full table.
    band : int, default 16 (:data:`mocapshape.elastic.BAND`)
        Half-width, in grid cells, of the band around the coarse path.
    """

    geometry: str = "directions"
    heading: str = "free"
    analysis_rate: float = 60.0
    cutoff: float = 6.0
    joint_weights: tuple[tuple[str, float], ...] | Mapping[str, float] = ()
    joints: tuple[str, ...] | None = None
    exclude: tuple[str, ...] = ()
    translation_weight: float = 1.0
    align: bool = True
    max_step: int = 7
    coarse_to_fine: bool = True
    band: int = BAND

    def __post_init__(self) -> None:
        weights = self.joint_weights
        items = weights.items() if isinstance(weights, Mapping) else weights
        normalized = tuple(sorted((str(name), _weight(value, f"joint weight of {name!r}")) for name, value in items))
        object.__setattr__(self, "joint_weights", normalized)
        if self.joints is not None:
            object.__setattr__(self, "joints", _names(self.joints, "joints"))
        object.__setattr__(self, "exclude", _names(self.exclude, "exclude"))
        object.__setattr__(self, "translation_weight", _weight(self.translation_weight, "translation_weight"))
        object.__setattr__(self, "analysis_rate", _weight(self.analysis_rate, "analysis_rate"))
        object.__setattr__(self, "cutoff", _weight(self.cutoff, "cutoff"))
        if self.geometry not in GEOMETRIES:
            raise ArgumentError(f"geometry must be one of {', '.join(GEOMETRIES)}, got {self.geometry!r}")
        if self.heading not in HEADINGS:
            raise ArgumentError(f"heading must be one of {', '.join(HEADINGS)}, got {self.heading!r}")
        # the filter's Gaussian (smoothing.sigma_seconds) spans +-3 sigma, in frames of at least MIN_FRAME_TIME s
        if self.cutoff > 0 and not math.isfinite(
            3 * math.sqrt(math.log(2.0)) / (2 * math.pi * self.cutoff) / MIN_FRAME_TIME
        ):
            raise ArgumentError(
                f"cutoff {self.cutoff:g} Hz gives an infinitely long filter kernel; use 0 for no filter, or a cutoff "
                "of at least 1e-300 Hz"
            )
        if 0 < self.analysis_rate < 2 * self.cutoff:
            raise ArgumentError(
                f"analysis_rate {self.analysis_rate:g} Hz cannot hold the cutoff {self.cutoff:g} Hz; "
                "use at least twice the cutoff (or 0 to keep each file's frames)"
            )
        if isinstance(self.max_step, bool) or not isinstance(self.max_step, int) or not 1 <= self.max_step <= 20:
            raise ArgumentError(f"max_step must be a whole number from 1 to 20, got {self.max_step!r}")
        if isinstance(self.band, bool) or not isinstance(self.band, int) or self.band < 1:
            raise ArgumentError(f"band must be a whole number of at least 1, got {self.band!r}")

    @property
    def weights_by_joint(self) -> dict[str, float]:
        """``joint_weights`` as a dict."""
        return dict(self.joint_weights)

    def weight_of(self, joint: str) -> float:
        """The weight given to ``joint`` by ``joint_weights`` (1 if it is not named)."""
        return self.weights_by_joint.get(joint, 1.0)

    def to_dict(self) -> dict[str, Any]:
        """The fields as JSON-ready values (``joint_weights`` as an object)."""
        values = asdict(self)
        values["joint_weights"] = self.weights_by_joint
        values["joints"] = None if self.joints is None else list(self.joints)
        values["exclude"] = list(self.exclude)
        return values

    def to_json(self) -> str:
        """Canonical JSON: sorted keys, no spaces; equal metrics give equal text.

        >>> Metric(max_step=5).to_json()[:60]
        '{"align":true,"analysis_rate":60.0,"band":16,"coarse_to_fine'
        """
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"), allow_nan=False)

    @classmethod
    def from_json(cls, text: str) -> "Metric":
        """The metric whose :meth:`to_json` is ``text``.

        >>> Metric.from_json(Metric(exclude=("LThumb",)).to_json()) == Metric(exclude=("LThumb",))
        True
        """
        values = json.loads(text)
        known = {f.name for f in fields(cls)}
        unknown = set(values) - known
        if unknown:
            raise ArgumentError(f"unknown metric fields: {listed(sorted(unknown))}")
        if values.get("joints") is not None:
            values["joints"] = tuple(values["joints"])
        values["exclude"] = tuple(values.get("exclude", ()))
        return cls(**values)


def _weight(value: Any, what: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ArgumentError(f"{what} must be a number, got {value!r}") from None
    if not (math.isfinite(number) and number >= 0):
        raise ArgumentError(f"{what} must be a finite number >= 0, got {value!r}")
    return number


def _names(names: Iterable[str] | str, what: str) -> tuple[str, ...]:
    if isinstance(names, str):
        raise ArgumentError(f"{what} must be a sequence of joint names, not the string {names!r}")
    return tuple(str(name) for name in names)


def read_name_table(path: str | Path, what: str, example: str) -> list[tuple[int | None, Any, Any]]:
    """Rows ``(line, name, value)`` of a small table file: a JSON object ``{name: value}`` (line None), or lines of
    two columns ``name,value`` (CSV) or ``name value``; blank lines and lines starting with ``#`` are skipped.

    ``what`` names the file in messages and ``example`` shows its JSON form. Raises :class:`InputNotFoundError`
    for a missing file and :class:`MotionDataError` for one that is not UTF-8, not valid JSON, not an object, or
    has a line of another width.
    """
    if not Path(path).is_file():
        raise InputNotFoundError(f"{path}: no such {what} file")
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        reason = "not UTF-8 text" if isinstance(error, UnicodeDecodeError) else error.strerror
        raise MotionDataError(f"{path}: cannot read the {what} ({reason})") from None
    if Path(path).suffix.lower() == ".json" or text.lstrip().startswith("{"):
        try:
            data = json.loads(text, object_pairs_hook=_pairs)
        except json.JSONDecodeError as error:
            raise MotionDataError(f"{path}:{error.lineno}: not valid JSON ({error.msg})") from None
        except RecursionError:
            raise MotionDataError(f"{path}: not a {what} file (nested too deeply)") from None
        if not isinstance(data, _Pairs):
            raise MotionDataError(f"{path}: a {what} is a JSON object {example}")
        names = [name for name, _ in data]
        twice = sorted({name for name in names if names.count(name) > 1})
        if twice:
            raise MotionDataError(f"{path}: the {what} names {listed(map(repr, twice))} more than once")
        return [(None, name, _plain(value)) for name, value in data]
    rows: list[tuple[int | None, Any, Any]] = []
    for number, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        cells = next(csv.reader([line])) if "," in line else line.split()
        if len(cells) != 2:
            raise MotionDataError(f"{path}:{number}: a {what} line has two columns, got {len(cells)}")
        rows.append((number, cells[0].strip(), cells[1].strip()))
    return rows


class _Pairs(list):
    """A JSON object's (key, value) pairs in file order, duplicates kept (json.loads keeps the last silently)."""


def _pairs(pairs: list) -> "_Pairs":
    return _Pairs(pairs)


def _plain(value: Any) -> Any:
    """A value read with :func:`_pairs` as plain JSON again (objects as dicts), for messages."""
    if isinstance(value, _Pairs):
        return {key: _plain(item) for key, item in value}
    return [_plain(item) for item in value] if isinstance(value, list) else value


def read_joint_weights(path: str | Path) -> dict[str, float]:
    """Joint weights from a JSON object ``{"joint": weight}`` or lines ``joint,weight`` / ``joint weight``."""
    result = {}
    for line_number, name, value in read_name_table(path, "joint-weights", '{"joint": weight}'):
        try:
            weight = float(value)
            if not (math.isfinite(weight) and weight >= 0):
                raise ValueError
        except (TypeError, ValueError):
            raise MotionDataError(
                f"{located(path, line_number)}weight of {name!r} must be a non-negative number, got {repr(value)[:60]}"
            ) from None
        result[name] = weight
    return result

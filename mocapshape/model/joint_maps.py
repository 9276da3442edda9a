"""Joint maps: renaming a second skeleton's joints into the first's names (``{"theirs": "ours"}``).

A map is a dict, a JSON file (an object of names) or a two-column CSV file (``theirs,ours``; a header row naming
``theirs,ours`` is skipped), or a built-in preset naming a convention:

=========== =========================================================================================
``cmu-mb``   CMU, MotionBuilder-friendly release (cgspeed): ``LeftUpLeg``, ``LeftHandIndex1``/``LFingers``
``cmu-max``  CMU, 3ds Max-friendly release: ``LeftHip``, ``LeftCollar``, ``lhand``, ``LFingers``
``xia``      Xia et al. 2015, retargeted to the CMU skeleton (the ``cmu-mb`` names)
``bandai``   Bandai-Namco Research motion datasets: ``UpperLeg_L``, ``Shoulder_L``, ``Chest``
``lafan``    Ubisoft LaFAN1: ``LeftToe``, ``Spine2``
``mixamo``   Adobe Mixamo: the ``mixamorig:`` prefix on LaFAN-like names (also accepted as ``mixamorig:``)
=========== =========================================================================================

A preset renames into its own convention: each joint of the second motion is recognized in whichever convention
covers most of that motion's names (each convention is a table from a shared list of anatomical names), and takes
the preset's name for it. Joints a convention does not know keep their names. ``auto`` tries every preset and
picks one only when exactly one makes the two trees match (presets giving the same names count once).

Public names: PRESETS, preset_map, load_joint_map, parse_joint_map, resolve_joint_map, check_map_names.
"""

from collections.abc import Mapping
from pathlib import Path

from ..errors import ArgumentError, MotionDataError, SkeletonMismatchError, listed, located
from .correspondence import match_joints
from .joint_presets import ALIASES as _ALIASES
from .joint_presets import PRESETS
from .metric import read_name_table
from .skeleton import Skeleton, name_problem


def _convention_of(names: tuple[str, ...]) -> dict[str, list[str]] | None:
    """The convention that knows most of ``names`` (None if none knows at least half of them)."""
    best, best_count = None, 0
    for table in PRESETS.values():
        known = {n for names_ in table.values() for n in names_}
        count = sum(n in known for n in names)
        if count > best_count:
            best, best_count = table, count
    return best if best_count * 2 >= len(names) else None


def preset_map(preset: str, names: tuple[str, ...]) -> dict[str, str]:
    """The renaming of joints ``names`` into preset ``preset``'s convention (only the names that change)."""
    target = PRESETS[_ALIASES.get(preset, preset)]
    source = _convention_of(names)
    if source is None:
        return {}
    into = {}
    for key, theirs in source.items():
        if key in target:
            for name in theirs:
                if name in names and name != target[key][0]:
                    into[name] = target[key][0]
    return into


class LoadedMap(dict):
    """A joint map read from a file: a dict that remembers its ``source`` (the path), for messages."""

    source: str = ""


def load_joint_map(path: str | Path) -> dict[str, str]:
    """A joint map from a JSON object ``{"theirs": "ours"}`` or a two-column CSV file (``theirs,ours``).

    Raises :class:`MotionDataError` (exit 65) for a file that is not one, names that are empty or not text, or a
    name mapped twice, and :class:`InputNotFoundError` (66) for a missing file.
    """
    rows = read_name_table(path, "joint map", '{"theirs": "ours"}')
    if rows and rows[0][0] is not None and [str(c).lower() for c in rows[0][1:]] == ["theirs", "ours"]:
        rows = rows[1:]  # a CSV header
    mapping = LoadedMap()
    mapping.source = str(path)
    targets: dict[str, str] = {}
    for line, theirs, ours in rows:
        where = located(path, line)
        if not isinstance(theirs, str) or not isinstance(ours, str) or not theirs or not ours:
            raise MotionDataError(f"{where}joint names must be non-empty text, got {theirs!r}: {ours!r}")
        problem = name_problem(ours, words=False)
        if problem:
            raise MotionDataError(f"{where}joint {theirs!r} cannot be renamed {ours!r}: {problem}")
        if theirs in mapping:
            raise MotionDataError(f"{where}joint {theirs!r} is mapped twice")
        if ours in targets:
            raise MotionDataError(f"{where}{theirs!r} and {targets[ours]!r} are both mapped to {ours!r}")
        mapping[theirs], targets[ours] = ours, theirs
    return mapping


def check_map_names(mapping: Mapping[str, str]) -> None:
    """Refuse (ArgumentError, exit 2) a map that gives a joint a name that would not read back from BVH
    (:func:`~mocapshape.model.skeleton.name_problem`; whitespace included), naming it."""
    for theirs, ours in mapping.items():
        problem = name_problem(ours, words=False)
        if problem:
            raise ArgumentError(f"the joint map renames {theirs!r} to {ours!r}: {problem}")


def parse_joint_map(value: str | Path | Mapping[str, str] | None) -> Mapping[str, str] | str | None:
    """A joint map as given by a user: a preset's name or ``"auto"`` (returned as the name), else a map file,
    loaded (:func:`load_joint_map`). Raises :class:`ArgumentError` for a name that is neither a preset nor a file
    (exit 2) and :class:`InputNotFoundError` for a missing ``.json``/``.csv`` file (66)."""
    if value is None or isinstance(value, Mapping):
        return value
    key = str(value)
    if key == "auto" or _ALIASES.get(key, key) in PRESETS:
        return _ALIASES.get(key, key)
    if Path(key).exists() or Path(key).suffix.lower() in (".json", ".csv", ".txt"):
        return load_joint_map(key)
    raise ArgumentError(f"unknown joint map {key!r}: give a JSON or CSV file, 'auto', or one of {', '.join(PRESETS)}")


def _trees_match(first: Skeleton, second: Skeleton, mapping: Mapping[str, str]) -> bool:
    try:
        match_joints(first, second, tuple(mapping.get(n, n) for n in second.joint_names))
    except SkeletonMismatchError:
        return False
    return True


def _auto(first: Skeleton, second: Skeleton, common_joints: bool) -> tuple[dict[str, str], str]:
    """The one preset that makes the trees match (presets giving the same names count once); with
    ``common_joints``, where none does, the one that leaves the most joint names in common. Raises
    :class:`SkeletonMismatchError` saying which presets were tried when there is not exactly one."""
    renamings: dict[tuple[tuple[str, str], ...], list[str]] = {}  # distinct renamings -> presets
    for preset in PRESETS:
        mapping = preset_map(preset, second.joint_names)
        renamings.setdefault(tuple(sorted(mapping.items())), []).append(preset)
    matching = [key for key in renamings if _trees_match(first, second, dict(key))]
    if not matching and common_joints:
        shared = {
            key: len(set(first.joint_names) & {dict(key).get(n, n) for n in second.joint_names}) for key in renamings
        }
        matching = [key for key, count in shared.items() if count == max(shared.values())]
    if len(matching) != 1:
        found = "; ".join("/".join(renamings[key]) for key in matching) or "none"
        raise SkeletonMismatchError(
            f"--map auto: {'no preset' if not matching else 'more than one preset'} makes the trees match "
            f"(tried {', '.join(PRESETS)}; matching: {found})"
        )
    return dict(matching[0]), renamings[matching[0]][0]


def resolve_joint_map(
    joint_map: Mapping[str, str] | str | Path | None, first: Skeleton, second: Skeleton, *, common_joints: bool = False
) -> tuple[dict[str, str], str | None]:
    """The renaming (theirs to ours) that ``joint_map`` asks for between two skeletons, and the preset's name.

    ``joint_map`` is None, a dict, a preset name, ``"auto"`` or a map file's path. A dict or file naming a joint the
    second skeleton lacks raises :class:`MotionDataError`; an unknown preset (that is no file either) raises
    :class:`ArgumentError`; for ``auto`` see :func:`_auto`.
    """
    if joint_map is None:
        return {}, None
    if isinstance(joint_map, Mapping):
        mapping = dict(joint_map)
        check_map_names(mapping)
        missing = [name for name in mapping if name not in second.joint_names]
        if missing:
            raise MotionDataError(
                f"{located(getattr(joint_map, 'source', ''))}the joint map names {len(missing)} joints the second "
                f"skeleton does not have: {listed(missing)}"
            )
        return mapping, None
    parsed = parse_joint_map(joint_map)
    if not isinstance(parsed, str):
        return resolve_joint_map(parsed, first, second)[0], None
    if parsed == "auto":
        return _auto(first, second, common_joints)
    return preset_map(parsed, second.joint_names), parsed

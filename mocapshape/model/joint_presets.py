"""The joint-name conventions the joint-map presets rename into (pure data; :mod:`.joint_maps` uses them).

Each convention is a table from a shared anatomical key (the ``cmu-mb`` names) to the names one convention gives
that joint, read from one column of :data:`_ROWS`; right sides are made from the left by :func:`_sided`.

Public names: PRESETS, ALIASES.
"""


def _sided(table: dict[str, list[str]]) -> dict[str, list[str]]:
    """Add the right side of every ``Left``-named entry (``Left`` -> ``Right``, ``_L`` -> ``_R``, ...)."""
    swaps = (("Left", "Right"), ("_L", "_R"), ("LFingers", "RFingers"), ("LThumb", "RThumb"), ("lhand", "rhand"))
    out = dict(table)
    for key, names in table.items():
        if "Left" in key:

            def swap(name: str) -> str:
                for a, b in swaps:
                    name = name.replace(a, b)
                return name

            out[swap(key)] = [swap(n) for n in names]
    return out


# One row per joint: its anatomical key (the CMU MotionBuilder name), then its names in cmu-mb, cmu-max, bandai and
# lafan ("-": the convention has no such joint). In a cell, the first name is the one the preset writes; the others,
# after "/", are aliases met in real files. Left-side rows stand for both sides (:func:`_sided`).
_CONVENTIONS = ("cmu-mb", "cmu-max", "bandai", "lafan")
_ROWS = """
Hips            Hips                     Hips        Hips        Hips
LHipJoint       LHipJoint                LHipJoint   -           -
RHipJoint       RHipJoint                RHipJoint   -           -
LeftUpLeg       LeftUpLeg                LeftHip     UpperLeg_L  LeftUpLeg
LeftLeg         LeftLeg                  LeftKnee    LowerLeg_L  LeftLeg
LeftFoot        LeftFoot                 LeftAnkle   Foot_L      LeftFoot
LeftToeBase     LeftToeBase              LeftToe     Toes_L      LeftToe
LowerBack       LowerBack                lowerback   -           Spine
Spine           Spine                    Chest       Spine       Spine1
Spine1          Spine1                   Chest2      Chest       Spine2
Neck            Neck                     lowerneck   Neck        Neck
Neck1           Neck1                    Neck        -           -
Head            Head                     Head        Head        Head
LeftShoulder    LeftShoulder             LeftCollar  Shoulder_L  LeftShoulder
LeftArm         LeftArm                  LeftShoulder UpperArm_L LeftArm
LeftForeArm     LeftForeArm              LeftElbow   LowerArm_L  LeftForeArm
LeftHand        LeftHand                 LeftWrist   Hand_L      LeftHand
LeftFingerBase  LeftFingerBase           lhand       -           -
LeftHandIndex1  LeftHandIndex1/LFingers  LFingers    -           -
LeftThumb       LThumb                   LThumb      -           -
"""


def _convention(column: int) -> dict[str, list[str]]:
    """One convention's table (anatomical key -> its names) from column ``column`` of :data:`_ROWS`, both sides."""
    table = {}
    for row in _ROWS.split("\n"):
        cells = row.split()
        if cells and cells[column + 1] != "-":
            table[cells[0]] = cells[column + 1].split("/")
    return _sided(table)


_CMU_MB, _CMU_MAX, _BANDAI, _LAFAN = (_convention(k) for k in range(len(_CONVENTIONS)))
_MIXAMO = {key: [f"mixamorig:{n}" for n in names] for key, names in _LAFAN.items()}
for _side in ("Left", "Right"):
    _MIXAMO[f"{_side}ToeBase"] = [f"mixamorig:{_side}ToeBase"]
    _MIXAMO[f"{_side}HandIndex1"] = [f"mixamorig:{_side}HandIndex1"]
    _MIXAMO[f"{_side}Thumb"] = [f"mixamorig:{_side}HandThumb1"]

PRESETS: dict[str, dict[str, list[str]]] = {
    "cmu-mb": _CMU_MB,
    "cmu-max": _CMU_MAX,
    "xia": _CMU_MB,
    "bandai": _BANDAI,
    "lafan": _LAFAN,
    "mixamo": _MIXAMO,
}
ALIASES = {"mixamorig:": "mixamo", "mixamorig": "mixamo"}

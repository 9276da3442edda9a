"""The joint-name conventions the joint-map presets rename into (pure data; :mod:`.joint_maps` uses them).

Each convention is a table from a shared anatomical key (the ``cmu-mb`` names) to the names one convention gives
that joint; right sides are made from the left by :func:`_sided`.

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


# Anatomical names (the CMU MotionBuilder ones) -> each convention's names, the first of each list being the name
# the preset writes; the rest are aliases met in real files.
_CMU_MB = _sided(
    {
        "Hips": ["Hips"],
        "LHipJoint": ["LHipJoint"],
        "LeftUpLeg": ["LeftUpLeg"],
        "LeftLeg": ["LeftLeg"],
        "LeftFoot": ["LeftFoot"],
        "LeftToeBase": ["LeftToeBase"],
        "LowerBack": ["LowerBack"],
        "Spine": ["Spine"],
        "Spine1": ["Spine1"],
        "Neck": ["Neck"],
        "Neck1": ["Neck1"],
        "Head": ["Head"],
        "LeftShoulder": ["LeftShoulder"],
        "LeftArm": ["LeftArm"],
        "LeftForeArm": ["LeftForeArm"],
        "LeftHand": ["LeftHand"],
        "LeftFingerBase": ["LeftFingerBase"],
        "LeftHandIndex1": ["LeftHandIndex1", "LFingers"],
        "LeftThumb": ["LThumb"],
    }
)
_CMU_MB["RHipJoint"] = ["RHipJoint"]
_CMU_MAX = _sided(
    {
        "Hips": ["Hips"],
        "LHipJoint": ["LHipJoint"],
        "LeftUpLeg": ["LeftHip"],
        "LeftLeg": ["LeftKnee"],
        "LeftFoot": ["LeftAnkle"],
        "LeftToeBase": ["LeftToe"],
        "LowerBack": ["lowerback"],
        "Spine": ["Chest"],
        "Spine1": ["Chest2"],
        "Neck": ["lowerneck"],
        "Neck1": ["Neck"],
        "Head": ["Head"],
        "LeftShoulder": ["LeftCollar"],
        "LeftArm": ["LeftShoulder"],
        "LeftForeArm": ["LeftElbow"],
        "LeftHand": ["LeftWrist"],
        "LeftFingerBase": ["lhand"],
        "LeftHandIndex1": ["LFingers"],
        "LeftThumb": ["LThumb"],
    }
)
_CMU_MAX["RHipJoint"] = ["RHipJoint"]
_BANDAI = _sided(
    {
        "Hips": ["Hips"],
        "Spine": ["Spine"],
        "Spine1": ["Chest"],
        "Neck": ["Neck"],
        "Head": ["Head"],
        "LeftShoulder": ["Shoulder_L"],
        "LeftArm": ["UpperArm_L"],
        "LeftForeArm": ["LowerArm_L"],
        "LeftHand": ["Hand_L"],
        "LeftUpLeg": ["UpperLeg_L"],
        "LeftLeg": ["LowerLeg_L"],
        "LeftFoot": ["Foot_L"],
        "LeftToeBase": ["Toes_L"],
    }
)
_LAFAN = _sided(
    {
        "Hips": ["Hips"],
        "LowerBack": ["Spine"],
        "Spine": ["Spine1"],
        "Spine1": ["Spine2"],
        "Neck": ["Neck"],
        "Head": ["Head"],
        "LeftShoulder": ["LeftShoulder"],
        "LeftArm": ["LeftArm"],
        "LeftForeArm": ["LeftForeArm"],
        "LeftHand": ["LeftHand"],
        "LeftUpLeg": ["LeftUpLeg"],
        "LeftLeg": ["LeftLeg"],
        "LeftFoot": ["LeftFoot"],
        "LeftToeBase": ["LeftToe"],
    }
)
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

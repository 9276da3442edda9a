"""Read a BVH back through Blender's own importer (run with a Python that has ``bpy``); write what it saw as JSON.

Usage: python tests/blender_readback.py IN.bvh OUT.json

Identity axes (axis_forward='Y', axis_up='Z'), so Blender world coordinates equal BVH coordinates. Writes the
frame count, the fps, joint names and the world position of every joint head for every frame (float32 inside).
"""

import json
import sys

import bpy


def main(source: str, target: str) -> None:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_anim.bvh(
        filepath=source,
        axis_forward="Y",
        axis_up="Z",
        rotate_mode="NATIVE",
        update_scene_fps=True,
        update_scene_duration=True,
    )
    scene = bpy.context.scene
    armature = next(o for o in scene.objects if o.type == "ARMATURE")
    action = armature.animation_data.action
    if hasattr(action, "fcurves"):  # Blender 4 and older
        curves = list(action.fcurves)
    else:  # Blender 5: slotted actions
        from bpy_extras import anim_utils

        curves = list(anim_utils.action_get_channelbag_for_slot(action, armature.animation_data.action_slot).fcurves)
    counts = {len(curve.keyframe_points) for curve in curves}
    first = round(curves[0].keyframe_points[0].co[0])
    frames = []
    for frame in range(first, first + max(counts)):
        scene.frame_set(frame)
        frames.append([list((armature.matrix_world @ bone.matrix).to_translation()) for bone in armature.pose.bones])
    with open(target, "w") as stream:
        json.dump(
            {
                "frames": len(frames),
                "keyframe_counts": sorted(counts),
                "fps": scene.render.fps / scene.render.fps_base,
                "joints": [bone.name for bone in armature.pose.bones],
                "positions": frames,
            },
            stream,
        )


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])

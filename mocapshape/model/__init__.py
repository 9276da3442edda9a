"""A motion and what it is made of: the skeleton tree (:mod:`.skeleton`), the motion and its forward kinematics
(:mod:`.motion`), joint correspondence and joint maps (:mod:`.correspondence`, :mod:`.joint_maps`), everyday edits
(:mod:`.editing`), the metric (:mod:`.metric`) and the two configurations that turn a motion into a curve
(:mod:`.configuration`, :mod:`.joint_rotations`, :mod:`.bone_directions`).
"""

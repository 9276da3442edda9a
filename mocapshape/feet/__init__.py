"""Feet: contacts from the tree (:mod:`.contacts`), foot quality measures (:mod:`.footskate`), footplant enforcement
by two-bone IK (:mod:`.footplant`) and landmarks for the time warp (:mod:`.landmarks`).
"""

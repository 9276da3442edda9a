"""Feet: contacts from the tree (:mod:`.contacts`), foot quality measures (:mod:`.footskate`), footplant enforcement
by two-bone IK (:mod:`.footplant`; its IK :mod:`.ik`, targets :mod:`.targets`, single pass :mod:`.correction` and
releases :mod:`.release`) and landmarks for the time warp (:mod:`.landmarks`).
"""

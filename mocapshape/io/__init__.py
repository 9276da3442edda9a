"""Files: BVH reading and writing (:mod:`.bvh`) and its text parser (:mod:`.bvh_parse`), atomic output and strict
JSON (:mod:`.output`), joint positions as CSV, NPZ or JSON (:mod:`.export`) and number-pair tables (:mod:`.tables`).
"""

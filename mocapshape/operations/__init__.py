"""What users run: prepare a motion's analysis curve (:mod:`.prepared`), compare (:mod:`.comparison`, the one
comparison path), align (:mod:`.alignment`), blend (:mod:`.blending`), close into loops (:mod:`.closing`) and
concatenate clips (:mod:`.concat`).
"""

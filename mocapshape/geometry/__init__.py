"""Arrays only: SO(3) (:mod:`.so3`), the product manifolds of R^3, SO(3) and S^2 factors (:mod:`.manifold`),
SRVs on them (:mod:`.srv`), low-pass filtering on the group (:mod:`.smoothing`) and the turn about the up axis
(:mod:`.heading`). Nothing here knows of skeletons or files.
"""

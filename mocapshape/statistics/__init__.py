"""Statistics of motion sets on the shape space (docs/METHOD.md section 15): the elastic (Karcher) mean with every
motion registered to it, principal modes (tangent PCA at the mean), gait cycles and their joint-angle bands.

- :mod:`.projection`: node SRVs as functions (inner products, registered SRVs projected onto a grid);
- :mod:`.registration`: every motion registered to a mean, in this process, local workers or on Dask;
- :mod:`.karcher`: the iteration on arrays (step control, stopping rule, centring of the warps);
- :mod:`.curves`: turning, start poses and rotations averaged, SRVs mapped back to curves;
- :mod:`.feet`: the mean's footplants from its inputs';
- :mod:`.mean`: :func:`mean` and :class:`MeanResult`;
- :mod:`.modes`: :func:`modes` and :class:`ModeModel`;
- :mod:`.cycles`: gait cycles of a take and joint-angle bands over the normalized cycle.
"""

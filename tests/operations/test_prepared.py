"""The geometry registry: one factory per geometry name a metric can give; an unknown one is an error."""

import dataclasses

import pytest

from mocapshape import read
from mocapshape.errors import ArgumentError
from mocapshape.model import metric
from mocapshape.operations.prepared import GEOMETRIES, configuration_for

from conftest import FIXTURES


def test_every_geometry_a_metric_names_has_one_factory_and_an_unknown_one_is_an_error():
    assert set(GEOMETRIES) == set(metric.GEOMETRIES)
    walk = read(FIXTURES / "cmu_131_01_walk.bvh")[1:50]
    for name in GEOMETRIES:
        assert configuration_for(walk, metric.Metric(geometry=name)).geometry == name
    unknown = dataclasses.replace(metric.Metric(), geometry="rotations")
    object.__setattr__(unknown, "geometry", "quaternions")  # past the Metric's own check
    with pytest.raises(ArgumentError, match="no geometry 'quaternions'"):
        configuration_for(walk, unknown)

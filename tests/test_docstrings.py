"""The examples in the public docstrings run and give what they show."""
import doctest

import pytest

import diskjet.parameters
import diskjet.particles
import diskjet.physics.boundary
import diskjet.physics.hydro
import diskjet.simulation
import diskjet.units


@pytest.mark.parametrize("module", [diskjet.simulation, diskjet.particles, diskjet.physics.hydro,
                                    diskjet.physics.boundary, diskjet.units, diskjet.parameters])
def test_docstring_examples(module):
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0

"""Shared fixtures: the default scenario with and without noise and lens (helpers live in helpers.py)."""

from __future__ import annotations

import pytest
from hypothesis import settings

from stereocal.camera import Distortion
from stereocal.scene import Scenario, generate


# The same examples on every run and machine: a CI failure can be replayed.
settings.register_profile("stereocal", derandomize=True, print_blob=True)
settings.load_profile("stereocal")


@pytest.fixture(scope="session")
def default_data():
    return generate(Scenario())


@pytest.fixture(scope="session")
def clean_data():
    """The default rig with zero noise (distortion kept)."""
    return generate(Scenario(noise_sigma=0.0))


@pytest.fixture(scope="session")
def pinhole_data():
    """The default rig with zero noise and zero distortion."""
    return generate(Scenario(noise_sigma=0.0, distortion_left=Distortion(), distortion_right=Distortion()))


"""The exploration-noise benchmark measures what it says: no noise moves nothing, small noise moves the
spot in proportion (a linear response of the spot to small DOF moves)."""

import numpy as np

from benchmarks.exploration_noise import noise_kicks
from tests.conftest import committed


def test_no_noise_moves_nothing_and_small_noise_moves_the_spot_in_proportion():
    beamline = committed("system1")
    assert np.abs(noise_kicks(beamline, 0.0, 64, seed=0)).max() < 1e-9
    small, large = (np.median(noise_kicks(beamline, sigma, 64, seed=0)) for sigma in (0.01, 0.05))
    assert large > 0.05  # sigma 0.05 of a step moves system1's spot by about a tenth of a mm
    assert 0.12 < small / large < 0.28  # a fifth of the noise, a fifth of the move

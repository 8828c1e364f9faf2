"""The twin against xrt on the same rays (a small version of ``benchmarks/compare_xrt.py``); skipped
cleanly where xrt is not installed. Hit points agree to 1e-6 mm, directions to 1e-9 rad, fates exactly."""

import numpy as np
import pytest

import optics_twin
from tests.conftest import REPO

pytest.importorskip("xrt", reason="xrt (a peer tracer) is not installed")

from benchmarks.compare_xrt import compare, random_settings  # noqa: E402

EXAMPLES = ["kb_blop.yaml", "kb_synchrotron.yaml", "toroid_slope_errors.yaml"]


@pytest.mark.parametrize("name", EXAMPLES)
def test_the_twin_and_xrt_agree_ray_by_ray(name):
    beamline = optics_twin.load(REPO / "beamlines" / name)
    on_camera = 0
    for dofs in random_settings(beamline, 3, seed=1):
        agreement = compare(beamline, dofs, n_rays=400, seed=1)
        assert np.nanmax(agreement.hit_max) < 1e-6  # mm
        assert np.nanmax(agreement.direction_max) < 1e-9  # rad
        assert agreement.same_fate == 1.0
        if not np.isnan(agreement.detector_max):  # a setting may put the spot off the camera in both
            assert agreement.detector_max < 1e-6
            on_camera += 1
    assert on_camera >= 2

"""benchmarks.levers_layout: system1's layout read from the first-order levers of its samples."""

import numpy as np
import pytest

from benchmarks.levers_layout import GEOMETRY, build, levers, raw_beamline


def test_the_levers_give_system1s_radii_and_distances(reference_dir):
    # the paper's Zemax samples: m1 1000 mm, m2 300 mm (both at 45 degrees), 206.6 mm apart, camera 90 mm on
    data = np.load(reference_dir / "system1_zemax.npz")
    whole = (np.abs(data["state"][:, 0]) < 2.5) & (np.abs(data["state"][:, 1]) < 2.0) & (data["state"][:, 2] > 0)
    found = levers(data["params"][whole], data["state"][whole])
    assert found["R1"] == pytest.approx(1000.0, rel=0.005)
    assert found["R2"] == pytest.approx(300.0, rel=0.005)
    assert found["L"] == pytest.approx(90.0, rel=0.002)
    assert found["D1"] == pytest.approx(206.6, rel=0.005)


def test_a_layout_traced_has_the_levers_it_was_built_from():
    # the layout's own levers, by finite differences of the chief ray, give back its numbers
    g = dict.fromkeys(GEOMETRY, 0.0) | {"D1": 200.0, "L": 80.0, "R1": 900.0, "R2": 320.0}
    twin = build(raw_beamline(g))
    rng = np.random.default_rng(0)
    dofs = rng.uniform(-1e-3, 1e-3, size=(400, 12))  # small moves: the plane of the response is its levers
    u, v = twin.chief_ray_hit(dofs, len(dofs))
    state = np.c_[u.numpy(), v.numpy(), np.zeros((len(dofs), 2))]
    found = levers(dofs, state)
    for name in ("R1", "R2", "L", "D1"):
        assert found[name] == pytest.approx(g[name], rel=1e-3)


def test_bad_input_is_a_clear_error(reference_dir, tmp_path, capsys):
    from benchmarks.levers_layout import main

    out = str(tmp_path / "x.yaml")
    assert main([str(reference_dir / "system1_zemax.npz"), "--out", out, "--transfer-part", "0"]) == 2
    assert "--transfer-part 0: must be between 1 and" in capsys.readouterr().err
    assert main([str(reference_dir / "system2_zemax.npz"), "--out", out]) == 2
    assert "system1's DOFs" in capsys.readouterr().err

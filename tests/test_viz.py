"""Views: a headless Rerun recording read back and compared with the tracer, meshes against the
analytic surfaces, and the matplotlib layout. Nothing here spawns a viewer."""

import numpy as np
import pytest
import rerun.chunk as rc

from optics_twin.apertures import CircularAperture, RectangularAperture
from optics_twin.surfaces import Cylinder, Paraboloid, Plane, Sphere
from optics_twin.trace import main as trace_main
from optics_twin.tracer import Mirror
from tests.conftest import KB, REPO, SYSTEM2, committed, tiny_train_config
from viz.layout import main as layout_main
from viz.meshes import mirror_mesh


def read_rrd(path):
    """{entity path: [record batch, ...]} of a saved recording."""
    entities = {}
    for chunk in rc.RrdReader(str(path)).store().stream():
        entities.setdefault(str(chunk.entity_path), []).append(chunk.to_record_batch())
    return entities


def list_lengths(batches, column):
    return [len(row) for batch in batches for row in batch.column(column).to_pylist() if row is not None]


def test_trace_recording_matches_the_tracer(tmp_path):
    path = tmp_path / "trace.rrd"
    settings = ["--set", "m1.y=1.9", "--set", "m3.tilt_x=0.09"]  # clip some rays at m1 and the detector
    assert trace_main([str(SYSTEM2), *settings, "--save", str(path), "--max-rays", "300"]) == 0
    entities = read_rrd(path)
    schema = str(rc.RrdReader(str(path)).store().schema())
    beamline = committed("system2")
    for name in [m.name for m in beamline.mirrors] + ["detector"]:
        assert f"/world/beamline/{name}" in entities
    for entity in ("/world/source", "/detector/hits", "/detector/ellipse", "/detector/image", "/detector/sensor"):
        assert entity in entities, entity
    assert "Mesh3D" in schema and "LineStrips3D" in schema and "Transform3D" in schema

    spot = beamline.spot(offsets=beamline.offsets_from_settings({"m1.y": 1.9, "m3.tilt_x": 0.09}))
    lost_at = spot.result.lost_at[0, :300].numpy()
    names = beamline.element_names
    expected = {"arrived": int((lost_at < 0).sum())}
    expected.update({f"lost_at_{n}": int((lost_at == k).sum()) for k, n in enumerate(names)})
    assert sum(v for k, v in expected.items() if k != "arrived") > 0  # the case does exercise losses
    for key, count in expected.items():
        strips = list_lengths(entities[f"/world/rays/{key}"], "LineStrips3D:strips")
        assert sum(strips) == count, key
    hits = list_lengths(entities["/detector/hits"], "Points2D:positions")
    assert hits == [int(spot.stats.arrived[0])]


@pytest.mark.parametrize(
    "surface, aperture, facing",
    [
        (Plane(), CircularAperture(25.4), 1.0),
        (Sphere(radius=200.0), CircularAperture(25.4), -1.0),
        (Cylinder(radius=150.0, axis="x"), RectangularAperture(30.0, 20.0), 1.0),
        (Paraboloid(focal_length=100.0), CircularAperture(12.7, (0.0, 15.0)), -1.0),
    ],
    ids=["plane", "sphere", "cylinder", "off-axis paraboloid"],
)
def test_meshes_lie_on_the_analytic_surface(surface, aperture, facing):
    mesh = mirror_mesh(Mirror("m", surface, aperture, facing), resolution=24)
    v = mesh.vertices
    assert np.abs(v[:, 2] - facing * surface.sag(v[:, 0], v[:, 1])).max() < 1e-9  # vertices on the surface
    centroids = mesh.triangles_center  # facet centres: chord error, stated tolerance 5 um at resolution 24
    assert np.abs(centroids[:, 2] - facing * surface.sag(centroids[:, 0], centroids[:, 1])).max() < 5e-3
    inside = aperture.half_extent
    assert np.abs(v[:, 0] - aperture.center[0]).max() <= inside[0] + 1e-9


def test_layout_png_is_written(tmp_path):
    png = tmp_path / "layout.png"
    assert layout_main([str(REPO / "beamlines" / "system1.yaml"), "--png", str(png)]) == 0
    assert png.stat().st_size > 20_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("name", ["system1", "system2", "example_periscope_oap"])
def test_layout_names_do_not_overlap_mirrors_are_outlines_and_the_spot_panel_is_zoomed(name):
    import matplotlib.pyplot as plt

    from viz.layout import draw

    beamline = committed(name)
    fig = draw(beamline)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes[:2]:
        boxes = [t.get_window_extent(renderer) for t in ax.texts]
        assert len(boxes) == len(beamline.mirrors) + 1  # every mirror and the detector named once
        assert not any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1 :])
        assert len(ax.patches) >= len(beamline.mirrors)  # each mirror a filled outline
        # zoomed to the beam: every ray point inside the limits, and the beam spans a good part of them
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        rays = np.concatenate([np.c_[line.get_xdata(), line.get_ydata()] for line in ax.lines if line.get_lw() < 1])
        assert (rays[:, 0] >= x0).all() and (rays[:, 0] <= x1).all()
        assert (rays[:, 1] >= y0).all() and (rays[:, 1] <= y1).all()
        assert max(np.ptp(rays[:, 0]) / (x1 - x0), np.ptp(rays[:, 1]) / (y1 - y0)) > 0.6
    spot_ax = fig.axes[2]
    stats = beamline.spot().stats
    cx, cy, major = float(stats.state[0, 0]), float(stats.state[0, 1]), float(stats.major[0])
    scale = 1e3 if "(um)" in spot_ax.get_xlabel() else 1.0  # a micrometre spot is drawn in um
    assert (scale == 1e3) == (major < 0.025)
    (x0, x1), (y0, y1) = (tuple(v / scale for v in lim) for lim in (spot_ax.get_xlim(), spot_ax.get_ylim()))
    assert x0 < cx - major and cx + major < x1 and y0 < cy - major and cy + major < y1  # the ellipse is in view
    assert x1 - x0 < 0.5 * beamline.detector.width  # and fills the panel, not lost in the sensor
    plt.close(fig)


def test_episode_recording_has_steps_metrics_dofs_and_attention(tmp_path):
    from rl.train import train
    from viz.episode import main as episode_main

    config = tiny_train_config(tmp_path / "run", total_steps=480, eval_every=480, eval_episodes=10)
    run_dir = train(config)
    path = tmp_path / "episode.rrd"
    assert episode_main([str(run_dir / "last.pt"), "--save", str(path), "--max-steps", "3", "--epsilon", "1e-6"]) == 0
    entities = read_rrd(path)
    for entity in (
        "/metrics/wmae",
        "/metrics/epsilon",
        "/state/cx",
        "/target/cx",
        "/dofs/m1.tilt_x",
        "/attention",
        "/world/rays/arrived",
        "/detector/target",
    ):
        assert entity in entities, entity
    steps = {s for b in entities["/metrics/epsilon"] if "step" in b.schema.names for s in b.column("step").to_pylist()}
    assert steps == {0, 1, 2, 3}
    bars = [row for b in entities["/attention"] for row in b.column("BarChart:values").to_pylist()]
    assert len(bars) == 3


def test_a_grazing_beamline_is_drawn_readably(tmp_path):
    """The optics at the end of 30 m of drift get a second row stretched across the beam, in which the
    beam is seen to turn at each 3 mrad mirror; the micrometre focus is drawn in um; the recording has the
    stretched 2-D views, and a paper beamline has none of them."""
    import matplotlib

    matplotlib.use("Agg")
    from viz.layout import draw

    beamline = committed("kb_synchrotron")
    fig = draw(beamline)
    axes = fig.get_axes()
    titles = [ax.get_title() for ax in axes]
    assert any("the optics, side" in t for t in titles) and any("the optics, top" in t for t in titles)
    side = next(ax for ax in axes if "the optics, side" in ax.get_title())
    low, high = side.get_ylim()
    assert high - low < 20  # mm across: stretched to the beam, where the first row spans the mirrors' widths
    deflection = 2 * 3e-3 * (31_200 - 30_000)  # m1 turns the beam up by 6 mrad: 7 mm at the camera
    assert high - low > deflection
    spot_axis = next(ax for ax in axes if ax.get_title().startswith("detector spot"))
    assert "(um)" in spot_axis.get_xlabel() and "um" in spot_axis.get_title()
    path = tmp_path / "kb.rrd"
    assert trace_main([str(KB), "--save", str(path)]) == 0
    entities = read_rrd(path)
    assert "/optics/side/mirrors" in entities and "/optics/top/rays/arrived" in entities
    paper = tmp_path / "system2.rrd"
    assert trace_main([str(SYSTEM2), "--save", str(paper)]) == 0
    assert not any(e.startswith("/optics") for e in read_rrd(paper))
    assert not any("the optics" in ax.get_title() for ax in draw(committed("system2")).get_axes())

"""Bad beamline files: one clear message naming the file, the element and the field; CLI exit 2."""

import subprocess
import sys

import pytest
import yaml

import optics_twin
from optics_twin.schema import BeamlineError
from tests.conftest import SYSTEM1


def system1_raw():
    return yaml.safe_load(SYSTEM1.read_text())


def break_type(raw):
    raw["elements"][1]["type"] = "hyperbolic"


def break_radius(raw):
    del raw["elements"][1]["radius"]


def break_aperture(raw):
    raw["elements"][2]["aperture"] = {"diameter": -25.4}


def break_range(raw):
    raw["elements"][1]["adjust"] = {"tilt_x": [0.5, -0.5]}


def break_dof_name(raw):
    raw["elements"][2]["adjust"] = {"tilt_q": [-0.5, 0.5]}


def break_duplicate(raw):
    raw["elements"][2]["name"] = "m1"


CASES = {
    "unknown type": (break_type, "m1", "type", "unknown type 'hyperbolic'"),
    "missing radius": (break_radius, "m1", "radius", "missing"),
    "negative aperture": (break_aperture, "m2", "aperture.diameter", "greater than 0"),
    "inverted range": (break_range, "m1", "adjust.tilt_x.range", "inverted"),
    "unknown dof": (break_dof_name, "m2", "adjust.tilt_q", "'x', 'y', 'z', 'tilt_x', 'tilt_y' or 'tilt_z'"),
    "duplicate name": (break_duplicate, "m1", "name", "duplicate element name"),
}


def write_broken(tmp_path, breaker):
    raw = system1_raw()
    breaker(raw)
    path = tmp_path / "broken.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


@pytest.mark.parametrize("case", CASES)
def test_bad_file_message_names_file_element_and_field(tmp_path, case):
    breaker, element, field, text = CASES[case]
    path = write_broken(tmp_path, breaker)
    with pytest.raises(BeamlineError) as info:
        optics_twin.load(path)
    message = str(info.value)
    assert str(path) in message
    assert f"element '{element}'" in message
    assert f"field '{field}'" in message
    assert text in message


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES)
def test_cli_exits_2_without_traceback(tmp_path, case):
    breaker, element, field, _ = CASES[case]
    path = write_broken(tmp_path, breaker)
    proc = subprocess.run([sys.executable, "-m", "optics_twin.trace", str(path)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert f"element '{element}'" in proc.stderr and f"field '{field}'" in proc.stderr


def test_missing_and_unparsable_files(tmp_path):
    with pytest.raises(BeamlineError, match="cannot read"):
        optics_twin.load(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nelements: [\n")
    with pytest.raises(BeamlineError, match=r"not valid YAML at line \d+"):
        optics_twin.load(bad)


def test_typo_in_a_field_name_is_caught(tmp_path):
    raw = system1_raw()
    raw["elements"][1]["raduis"] = raw["elements"][1].pop("radius")
    path = tmp_path / "typo.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(BeamlineError) as info:
        optics_twin.load(path)
    assert "field 'raduis': unknown field" in str(info.value)
    assert "field 'radius': missing" in str(info.value)


def test_element_must_declare_adjust_or_fixed(tmp_path):
    raw = system1_raw()
    del raw["elements"][0]["fixed"]
    path = tmp_path / "undeclared.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(BeamlineError, match=r"element 'fold' \(elements\[0\]\), field 'adjust'"):
        optics_twin.load(path)


def test_source_and_detector_errors_are_named(tmp_path):
    raw = system1_raw()
    raw["source"]["waist"] = 0
    raw["detector"]["width"] = -1
    path = tmp_path / "bad_ends.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(BeamlineError) as info:
        optics_twin.load(path)
    assert "source, field 'waist'" in str(info.value) and "detector, field 'width'" in str(info.value)

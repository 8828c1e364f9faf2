"""Writing a calibrated beamline: the ordinary YAML schema, with a header and a ``calibration`` block.

The file is a valid beamline like any other (trace it, view it, distil it, train on it). The fitted
numbers go where the schema keeps them (poses, radii, the source, ``motion`` matrices, the detector's
``readout``); the ``calibration`` block records what was fitted, from which data (path and
SHA-256), with which settings and split, and the errors on the held-out samples. The physics ignores
that block (it is not part of the beamline's physics hash).
"""

from __future__ import annotations

from pathlib import Path

import yaml

from optics_twin.checkpoint_io import atomic_write_text
from optics_twin.schema import parse_beamline


class _Dumper(yaml.SafeDumper):
    """Block style for the structure, flow style for short lists of numbers and pose mappings."""


def _represent_list(dumper, data):
    flow = all(isinstance(v, int | float) for v in data) or all(isinstance(v, list) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow and len(data) <= 8)


def _represent_dict(dumper, data):
    flow = set(data) <= {"x", "y", "z", "tilt_x", "tilt_y", "tilt_z"} and data != {}
    return dumper.represent_mapping("tag:yaml.org,2002:map", data.items(), flow_style=flow)


_Dumper.add_representer(list, _represent_list)
_Dumper.add_representer(dict, _represent_dict)


def dump_beamline(raw: dict, header: str = "") -> str:
    """YAML text of a beamline dict, with ``header`` as comment lines; floats keep full precision."""
    body = yaml.dump(raw, Dumper=_Dumper, sort_keys=False, width=120, allow_unicode=True)
    comment = "".join(f"# {line}".rstrip() + "\n" for line in header.splitlines())
    return comment + body


def write_beamline(path: str | Path, raw: dict, header: str = "") -> None:
    """Validate ``raw`` as a beamline and write it to ``path`` (raises BeamlineError if it is not valid)."""
    text = dump_beamline(raw, header)
    parse_beamline(yaml.safe_load(text), str(path))  # what we write must read back as a valid beamline
    atomic_write_text(path, text)  # a full disk or a kill leaves the previous file whole

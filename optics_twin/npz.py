"""Reading ``.npz`` files a user gives, bounded: every member's header is checked before any array is read.

A ``.npz`` is a zip of ``.npy`` members; a small, highly compressed file can claim or unpack to arrays of
terabytes. :func:`load_arrays` reads the header of each requested member (its shape and dtype), refuses a
total over ``max_bytes`` or a dtype that is not a plain number, and only then loads (never with pickle).
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from optics_twin.errors import DataError

MAX_NPZ_BYTES = 2 * 1024**3  # 2 GiB of arrays: far above any dataset or replay buffer the project writes


def member_shapes(path: str | Path) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """``{name: (shape, dtype)}`` of every ``.npy`` member, from the headers alone."""
    shapes = {}
    try:
        with zipfile.ZipFile(path) as archive:
            for info in archive.infolist():
                if not info.filename.endswith(".npy"):
                    continue
                with archive.open(info) as handle:
                    version = np.lib.format.read_magic(handle)
                    read = (
                        np.lib.format.read_array_header_1_0
                        if version == (1, 0)
                        else np.lib.format.read_array_header_2_0
                    )
                    shape, _, dtype = read(handle)
                shapes[info.filename.removesuffix(".npy")] = (tuple(shape), dtype)
    except (OSError, zipfile.BadZipFile, ValueError) as error:
        raise DataError(f"{path}: not a readable .npz file ({error})") from None
    return shapes


def load_arrays(
    path: str | Path,
    names: tuple[str, ...],
    max_bytes: int = MAX_NPZ_BYTES,
    text: tuple[str, ...] = (),
    optional: tuple[str, ...] = (),
) -> dict[str, np.ndarray]:
    """The arrays ``names`` of the ``.npz`` at ``path``, after checking their headers (see the module doc).

    ``text``: members that hold a short string (a unicode scalar, at most 256 characters) instead of
    numbers; ``optional``: members loaded where present (older files lack them)."""
    shapes = member_shapes(path)
    missing = [n for n in names if n not in shapes and n not in optional]
    if missing:
        raise DataError(f"{path}: no array {', '.join(map(repr, missing))} (it has {sorted(shapes)})")
    names = tuple(n for n in names if n in shapes)
    total = 0
    for name in names:
        shape, dtype = shapes[name]
        if name in text:
            if dtype.kind != "U" or shape != () or dtype.itemsize > 4 * 256:
                raise DataError(f"{path}: {name!r} has dtype {dtype} and shape {shape}, not a short string")
            continue
        if dtype.kind not in "biuf" or dtype.hasobject:
            raise DataError(f"{path}: array {name!r} has dtype {dtype}, not plain numbers")
        total += int(np.prod(shape, dtype=np.float64)) * dtype.itemsize
    if total > max_bytes:
        raise DataError(
            f"{path}: its arrays claim {total / 1e9:.1f} GB, more than the {max_bytes / 1e9:.1f} GB allowed"
        )
    try:
        with np.load(path, allow_pickle=False) as data:
            return {name: np.asarray(data[name]) for name in names}
    except (OSError, ValueError, zipfile.BadZipFile) as error:
        raise DataError(f"{path}: cannot read its arrays ({error})") from None

"""Saving and reading checkpoints (surrogates, agents) safely, and checking they belong to a beamline.

A checkpoint is a ``torch.save`` of one dict of plain data: tensors, strings, numbers, booleans,
``None`` and nested dicts, lists and tuples of them (numpy arrays are stored as tensors). Reading
uses ``torch.load(weights_only=True)``, which refuses anything else: a ``.pt`` file crafted to run
code when unpickled is rejected before any of it runs. Every file also carries the SHA-256 of its
own content (:func:`content_digest`), checked on reading, so a file whose bytes were changed by accident
(truncated, corrupted in transfer, edited by hand) is refused instead of evaluated; weights that are not
finite, or complex, are refused too.

What the digest does not do: it has no key, so it does not authenticate a file. Anyone can edit a
checkpoint and recompute its digest; what protects against a hostile file is the weights-only reader,
the checks of every field before use, and, for the shipped files, the SHA-256 of each file's bytes in
``checkpoints/manifest.yaml`` (which a changed file no longer matches). Writes go to a temporary
file in the same folder that is then renamed over the target, so a kill during a save never leaves
a truncated checkpoint.

Every checkpoint records the beamline it was made with (its physics hash, see
:attr:`optics_twin.Beamline.sha256`); using it with another beamline is an error that names both.

Checkpoints written before this format (without a digest) can be converted once with
``python -m optics_twin.checkpoint_io upgrade OLD.pt NEW.pt`` (read weights-only as well).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import pickle
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import torch

from optics_twin.errors import CheckpointError, OpticsTwinError
from optics_twin.schema import BeamlineError

MAX_CHECKPOINT_BYTES = 2 * 1024**3
DIGEST_KEY = "sha256"
LEGACY_FORMATS = {"optics-twin-surrogate/1": "optics-twin-surrogate/2", "optics-twin-agent/1": "optics-twin-agent/2"}


def plain(obj):
    """``obj`` with numpy arrays as tensors and numpy scalars as Python numbers (what ``weights_only`` reads)."""
    if isinstance(obj, dict):
        return {k: plain(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [plain(v) for v in obj]
    if isinstance(obj, tuple):
        return tuple(plain(v) for v in obj)
    if isinstance(obj, np.ndarray):
        return torch.from_numpy(np.ascontiguousarray(obj).copy())
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def _update(h, obj) -> None:
    if isinstance(obj, dict):
        h.update(b"{")
        for key in sorted(obj, key=str):
            if key == DIGEST_KEY:
                continue
            h.update(repr(key).encode())
            _update(h, obj[key])
        h.update(b"}")
    elif isinstance(obj, list | tuple):
        h.update(b"[" if isinstance(obj, list) else b"(")
        for value in obj:
            _update(h, value)
        h.update(b"]")
    elif isinstance(obj, torch.Tensor):
        t = obj.detach().cpu().contiguous()
        h.update(f"T{t.dtype}{tuple(t.shape)}".encode())
        h.update(t.reshape(-1).view(torch.uint8).numpy().tobytes() if t.numel() else b"")
    else:
        h.update(f"{type(obj).__name__}:{obj!r}".encode())


def content_digest(payload: dict) -> str:
    """SHA-256 of a checkpoint's content: every key, value, tensor dtype, shape and byte (the digest key excluded)."""
    h = hashlib.sha256()
    _update(h, payload)
    return h.hexdigest()


def atomic_write(path: str | Path, write) -> None:
    """Call ``write(tmp_path)``, flush it to disk, then rename the temporary file over ``path`` (same folder, so
    the rename is atomic): a kill or a full disk leaves the previous file whole, never a truncated one."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        with open(tmp, "rb+") as handle:
            os.fsync(handle.fileno())  # the bytes are on disk before the name points at them
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it private; a checkpoint is an ordinary file
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    """:func:`atomic_write` of a text file (tables, reports, beamline files)."""
    atomic_write(path, lambda tmp: Path(tmp).write_text(text))


def atomic_write_rows(path: str | Path, rows: list[dict]) -> None:
    """:func:`atomic_write` of a CSV table: a header from the first row's keys, then every row."""
    import csv

    def write(tmp):
        with open(tmp, "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)

    atomic_write(path, write)


def save_checkpoint(path: str | Path, payload: dict) -> dict:
    """Write ``payload`` (with its digest added) to ``path`` atomically; return what was written."""
    payload = plain(dict(payload))
    payload[DIGEST_KEY] = content_digest(payload)
    atomic_write(path, lambda tmp: torch.save(payload, tmp))
    return payload


def _non_finite(obj, where="") -> str | None:
    if isinstance(obj, dict):
        for key, value in obj.items():
            found = _non_finite(value, f"{where}.{key}" if where else str(key))
            if found:
                return found
    elif isinstance(obj, list | tuple):
        for i, value in enumerate(obj):
            found = _non_finite(value, f"{where}[{i}]")
            if found:
                return found
    elif isinstance(obj, torch.Tensor):
        if obj.is_complex():  # no checkpoint of the project holds complex numbers
            return f"{where} (complex)"
        if obj.is_floating_point() and not torch.isfinite(obj).all():
            return where
    elif isinstance(obj, complex):
        return f"{where} (complex)"
    return None


def read_checkpoint(path: str | Path, fmt: str, what: str) -> dict:
    """The dict saved at ``path``, checked: plain data only, format ``fmt``, intact digest, finite tensors.

    Raises :class:`~optics_twin.errors.CheckpointError` with one line saying what is wrong; nothing in the file runs.
    """
    path = Path(path)
    if not path.exists():
        raise CheckpointError(f"{path}: cannot read the {what} checkpoint (no such file)")
    if not path.is_file():
        raise CheckpointError(f"{path}: cannot read the {what} checkpoint (not a regular file)")
    if not zipfile.is_zipfile(path):
        raise CheckpointError(f"{path}: cannot read the {what} checkpoint (not a torch checkpoint file)")
    if path.stat().st_size > MAX_CHECKPOINT_BYTES:
        raise CheckpointError(f"{path}: {path.stat().st_size / 1e9:.1f} GB is too large for a {what} checkpoint")
    try:
        saved = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:
        raise CheckpointError(
            f"{path}: refused to load the {what} checkpoint: it holds objects other than tensors and plain "
            "data, which could run code when loaded (an optics-twin checkpoint never does)"
        ) from None
    except (OSError, RuntimeError, EOFError, ValueError, zipfile.BadZipFile, AttributeError, ImportError) as error:
        raise CheckpointError(
            f"{path}: cannot read the {what} checkpoint ({str(error).splitlines()[0][:160]})"
        ) from None
    if not isinstance(saved, dict) or not str(saved.get("format", "")).startswith(fmt.rsplit("/", 1)[0]):
        raise CheckpointError(f"{path}: not an optics-twin {what} checkpoint")
    if saved.get("format") in LEGACY_FORMATS:
        raise CheckpointError(
            f"{path}: an old-format {what} checkpoint (no integrity digest); if you trust the file, convert it "
            f"once with: python -m optics_twin.checkpoint_io upgrade {path} NEW.pt"
        )
    if saved.get("format") != fmt:
        raise CheckpointError(f"{path}: {what} checkpoint format {saved.get('format')!r}; this version reads {fmt!r}")
    try:
        intact, bad = saved.get(DIGEST_KEY) == content_digest(saved), _non_finite(saved)
    except RecursionError:
        raise CheckpointError(f"{path}: the {what} checkpoint nests its data deeper than any checkpoint does") from None
    if not intact:
        raise CheckpointError(
            f"{path}: the {what} checkpoint is corrupted or was modified (its SHA-256 digest does not match)"
        )
    if bad:
        raise CheckpointError(f"{path}: the {what} checkpoint holds non-finite numbers (NaN or inf) in {bad}")
    return saved


def require_keys(path, saved: dict, keys: tuple[str, ...], what: str) -> None:
    """Raise a clear error if the checkpoint ``saved`` lacks any of ``keys``."""
    missing = [k for k in keys if k not in saved]
    if missing:
        raise CheckpointError(f"{path}: the {what} checkpoint lacks {', '.join(missing)}")


def check_same_beamline(beamline, saved: dict, what: str) -> None:
    """Raise unless ``beamline`` is the one (same physics hash) that the checkpoint ``saved`` was made with."""
    if not beamline.matches(saved["beamline_sha256"]):
        raise CheckpointError(
            f"{beamline.path}: the {what} was made with {saved['beamline_path']} "
            f"(physics sha256 {saved['beamline_sha256'][:12]}), not this beamline (sha256 {beamline.sha256[:12]}); "
            f"if only its description changed it would still match, so its optics differ"
        )


def _legacy_globals() -> list:
    """The types old-format checkpoints really hold besides tensors: numpy arrays, dtypes and scalars (the
    replay-buffer positions, RNG states and evaluation figures of the first formats)."""
    import numpy as np

    core = getattr(np, "_core", None) or np.core
    allowed = [np.ndarray, np.dtype, core.multiarray._reconstruct, core.multiarray.scalar]
    allowed += [type(np.dtype(code)) for code in "?bhilqBHILQefdgFDG" if hasattr(np, "dtypes")]
    return allowed


def upgrade(source: str | Path, target: str | Path) -> dict:
    """Convert an old-format checkpoint to the current format (with its digest).

    Old files are read with ``weights_only`` and an allow-list of the types they really contain
    (:func:`_legacy_globals`): a file that holds anything else, such as a crafted pickle that would run
    code, is refused before any of it runs.
    """
    try:
        with torch.serialization.safe_globals(_legacy_globals()):
            saved = torch.load(source, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as error:
        first = str(error).strip().splitlines()[0][:200] if str(error).strip() else "a type outside the allow-list"
        raise CheckpointError(
            f"{source}: holds more than an old checkpoint may (refused, nothing run): {first}"
        ) from None
    if not isinstance(saved, dict) or saved.get("format") not in LEGACY_FORMATS:
        raise CheckpointError(f"{source}: not an old-format optics-twin checkpoint")
    saved["format"] = LEGACY_FORMATS[saved["format"]]
    _refresh_beamline_hash(saved)
    return save_checkpoint(target, saved)


def _refresh_beamline_hash(saved: dict) -> None:
    """Old checkpoints recorded the SHA-256 of the beamline file's bytes; where that file is still
    unchanged on disk, record its physics hash instead (see :attr:`optics_twin.Beamline.sha256`)."""
    from optics_twin.beamline import load

    path = saved.get("beamline_path")
    if not path or not Path(path).is_file():
        return
    try:
        beamline = load(path)
    except BeamlineError:
        return
    if saved.get("beamline_sha256") == beamline.file_sha256:
        saved["beamline_sha256"] = beamline.sha256


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m optics_twin.checkpoint_io",
        description="Convert an old-format checkpoint to the current, digest-checked format.",
    )
    commands = parser.add_subparsers(dest="command", required=True)
    up = commands.add_parser("upgrade", help="convert OLD.pt to NEW.pt (read weights-only, nothing executed)")
    up.add_argument("old")
    up.add_argument("new")
    args = parser.parse_args(argv)
    try:
        upgrade(args.old, args.new)
    except (OpticsTwinError, OSError, pickle.UnpicklingError, RuntimeError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"wrote {args.new}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""What every command line here shares: one set of argument types that check units and ranges, and a
parser that shows each option's default and answers a bad option with one line and exit status 2.

Each type is a function for argparse's ``type=``: it returns the parsed value or raises
``argparse.ArgumentTypeError`` saying what was expected, so ``--seed -1``, ``--epsilon nan``,
``--device cuda`` on a CPU-only build or ``--out some_file.yaml/x.pt`` never reach the work (a missing
output folder is made).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

MAX_SEED = 2**32 - 1


class DefaultsHelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows an option's default unless there is none (None) or its help already says it."""

    def _get_help_string(self, action):
        text = action.help or ""
        if action.default is None or "default" in text:
            return text
        return super()._get_help_string(action)


class Parser(argparse.ArgumentParser):
    """argparse with defaults in ``--help`` and a one-line error (``prog: error: ...``, exit 2).

    A parser with a file option (:func:`output_file_of`) gets ``--overwrite``: without it, a file option that
    names an existing file is refused before any work (a rerun never replaces a result unasked).
    """

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", DefaultsHelpFormatter)
        super().__init__(*args, **kwargs)

    def add_argument(self, *args, **kwargs):
        action = super().add_argument(*args, **kwargs)
        writes = getattr(action.type, "writes_file", False) or getattr(action.type, "writes_folder", False)
        if writes and "--overwrite" not in self._option_string_actions:
            super().add_argument(
                "--overwrite", action="store_true", help="replace files the output options name if they exist"
            )
        return action

    def parse_known_args(self, args=None, namespace=None):
        namespace, extras = super().parse_known_args(args, namespace)
        inputs = set()  # every file the command was given to read (its positional files, existing_file options)
        for action in self._actions:
            value = getattr(namespace, action.dest, None)
            values = value if isinstance(value, list) else [value]
            if action.type is existing_file or not action.option_strings:
                inputs |= {Path(v).resolve() for v in values if isinstance(v, str) and Path(v).is_file()}
        for action in self._actions:
            value = getattr(namespace, action.dest, None)
            if getattr(action.type, "writes_folder", False) and value is not None and not namespace.overwrite:
                if Path(value).is_dir() and any(p.is_file() for p in Path(value).iterdir()):
                    self.error(
                        f"{action.option_strings[0]} {value}: holds results already; pass --overwrite to replace "
                        "them, or name a new folder"
                    )
            if not getattr(action.type, "writes_file", False) or value is None:
                continue
            option = action.option_strings[0] if action.option_strings else action.dest
            if Path(value).resolve() in inputs:
                self.error(f"{option} {value}: is a file this command reads; write a new file")
            if Path(value).exists() and not getattr(namespace, "overwrite", True):
                self.error(f"{option} {value}: exists; pass --overwrite to replace it, or name a new file")
        return namespace, extras

    def error(self, message: str):
        print(f"{self.prog}: error: {message} (see --help)", file=sys.stderr)
        raise SystemExit(2)


def _number(text: str, kind=float):
    try:
        value = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not {'an integer' if kind is int else 'a number'}") from None
    if kind is float and not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r}: must be a finite number")
    return value


def positive_int(text: str) -> int:
    value = _number(text, int)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value}: must be >= 1")
    return value


def nonnegative_int(text: str) -> int:
    value = _number(text, int)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value}: must be >= 0")
    return value


def seed(text: str) -> int:
    value = _number(text, int)
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"{value}: a seed must be in [0, {MAX_SEED}]")
    return value


def finite_float(text: str) -> float:
    return _number(text)


def positive_float(text: str) -> float:
    value = _number(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{value}: must be > 0")
    return value


def nonnegative_float(text: str) -> float:
    value = _number(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value}: must be >= 0")
    return value


def fraction(text: str) -> float:
    """A fraction in [0, 1)."""
    value = _number(text)
    if not 0.0 <= value < 1.0:
        raise argparse.ArgumentTypeError(f"{value}: must be in [0, 1)")
    return value


def row_range(text: str) -> tuple[int, int]:
    """``START:STOP``, rows of a data file (STOP exclusive), as ``(start, stop)`` with 0 <= start < stop."""
    try:
        start, stop = (int(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected START:STOP, two row indices") from None
    if not 0 <= start < stop:
        raise argparse.ArgumentTypeError(f"{text!r}: expected 0 <= START < STOP")
    return start, stop


def element_shape(text: str) -> tuple[str, str]:
    """``ELEMENT=SHAPE`` (an element's name and an aperture shape, checked where the beamline is known)."""
    name, _, shape = text.partition("=")
    if not name or not shape:
        raise argparse.ArgumentTypeError(f"{text!r}: expected ELEMENT=circle or ELEMENT=rectangle")
    return name, shape


def probability(text: str) -> float:
    """A probability in [0, 1]."""
    value = _number(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"{value}: must be in [0, 1]")
    return value


def at_least(minimum: int):
    def check(text: str) -> int:
        value = _number(text, int)
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{value}: must be >= {minimum}")
        return value

    check.__name__ = f"integer >= {minimum}"
    return check


def int_range(low: int, high: int):
    def check(text: str) -> int:
        value = _number(text, int)
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{value}: must be in [{low}, {high}]")
        return value

    check.__name__ = f"integer in [{low}, {high}]"
    return check


def float_range(low: float, high: float, low_open: bool = False):
    """A finite number in [low, high] (or (low, high] with ``low_open``)."""

    def check(text: str) -> float:
        value = _number(text, float)
        if value < low or value > high or (low_open and value == low):
            raise argparse.ArgumentTypeError(f"{value:g}: must be in {'(' if low_open else '['}{low:g}, {high:g}]")
        return value

    check.__name__ = f"number in {'(' if low_open else '['}{low:g}, {high:g}]"
    return check


def cuda_help() -> str:
    import torch

    return (
        f"this torch ({torch.__version__}) has no CUDA; for a GPU install a CUDA build of the same version, "
        f"e.g. pip install torch=={torch.__version__.split('+')[0]} --index-url https://download.pytorch.org/whl/cu126"
    )


def device(text: str) -> str:
    """A torch device that exists here: ``cpu``, ``cuda``, ``cuda:N`` (N < the GPUs present) or ``mps``."""
    import torch

    try:
        parsed = torch.device(text)
    except (RuntimeError, ValueError):
        raise argparse.ArgumentTypeError(f"{text!r} is not a torch device (cpu, cuda, cuda:0, ...)") from None
    if parsed.type == "cuda":
        if not torch.cuda.is_available():
            raise argparse.ArgumentTypeError(f"{text!r}: {cuda_help()}")
        if parsed.index is not None and parsed.index >= torch.cuda.device_count():
            raise argparse.ArgumentTypeError(f"{text!r}: only {torch.cuda.device_count()} CUDA device(s) here")
    elif parsed.type == "mps" and not torch.backends.mps.is_available():
        raise argparse.ArgumentTypeError(f"{text!r}: MPS is not available here")
    elif parsed.type not in ("cpu", "cuda", "mps"):
        raise argparse.ArgumentTypeError(f"{text!r}: use cpu or cuda")
    return text


def existing_file(text: str) -> str:
    if not Path(text).is_file():
        raise argparse.ArgumentTypeError(f"{text}: no such file")
    return text


def output_file(text: str) -> str:
    """A file to write: not a folder itself, and its folder exists or can be made (made here, before any work)."""
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: is a folder; give a file name")
    folder = path.resolve().parent
    ancestor = folder
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: its folder cannot be created, {ancestor} is a file")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"{text}: cannot write into {ancestor} (read-only or not ours)")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise argparse.ArgumentTypeError(f"{text}: cannot create its folder {path.parent} ({exc.strerror})") from None
    return text


REPOSITORY = Path(__file__).resolve().parents[1]
PROTECTED = ("checkpoints", "beamlines", "data")  # the repository's shipped inputs: no command writes there


def output_file_of(*suffixes: str):
    """An ``argparse`` type for a file to write with one of ``suffixes`` (e.g. ``".csv"``).

    Besides :func:`output_file`'s checks it refuses another suffix (a ``--out run/last.pt`` for a CSV would
    turn a checkpoint into a table) and overwriting a file the repository ships in ``checkpoints/``,
    ``beamlines/`` or ``data/`` (write elsewhere and copy it there, as checkpoints/manifest.yaml says).
    """

    def check(text: str) -> str:
        path = Path(text)
        if path.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(f"{text}: expected a {' or '.join(suffixes)} file")
        resolved = path.resolve()
        for folder in PROTECTED:
            if resolved.is_relative_to(REPOSITORY / folder) and resolved.exists():
                raise argparse.ArgumentTypeError(
                    f"{text}: a file the repository ships ({folder}/); write elsewhere (and copy it there if meant)"
                )
        return output_file(text)

    check.__name__ = "output_file_of"
    setattr(check, "writes_file", True)  # noqa: B010  (Parser: an existing file needs --overwrite)
    return check


def results_folder(text: str) -> str:
    """:func:`output_folder` for a command's results (tables, plots): :class:`Parser` refuses one that already
    holds files unless ``--overwrite`` is given."""
    return output_folder(text)


results_folder.writes_folder = True  # type: ignore[attr-defined]


def output_folder(text: str) -> str:
    """A folder to write into: it may not exist yet, but what would hold it must be a folder."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: exists and is not a folder")
    parent = path.resolve() if path.is_dir() else path.resolve().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: cannot be created under {parent}")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"{text}: cannot write into {parent} (read-only or not ours)")
    return text


def add_settings_option(parser: argparse.ArgumentParser) -> None:
    """``--set ELEMENT.FIELD=VALUE`` (repeatable): offset one pose number of any element from nominal."""
    parser.add_argument(
        "--set",
        dest="settings",
        action="append",
        default=[],
        metavar="ELEMENT.FIELD=VALUE",
        help=(
            "offset one pose number from nominal (mm for x, y, z; degrees for tilts; 'along': mm along the "
            "arriving beam, e.g. detector.along=2, a focus scan); repeatable"
        ),
    )


def option(
    help: str,
    kind: Callable[[str], Any] | None = None,
    *,
    default: Any = dataclasses.MISSING,
    default_factory: Any = dataclasses.MISSING,
    choices: Iterable[str] | None = None,
) -> Any:
    """A configuration field declared once, for a command line generated from its dataclass
    (:func:`add_config_options`): its default, ``help`` (with the unit) and ``kind``, the argument type
    that checks its range (None: a plain string, or an on/off switch where the default is a bool);
    ``choices``: the only values allowed. Use as ``epsilon: float = option("... mm", kind, default=0.05)``."""
    metadata = {"help": help, "kind": kind, "choices": tuple(choices) if choices is not None else None}
    if default_factory is not dataclasses.MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def add_config_options(parser: argparse.ArgumentParser, fields: Iterable[tuple[dataclasses.Field, Any]]) -> None:
    """One ``--flag-name`` per ``(field, default)`` declared with :func:`option`: a switch for a bool
    (``--x / --no-x``), a choice where it has choices, else its ``kind``. Every flag defaults to None (not
    given), so that a caller can tell a given value from the dataclass's default."""
    for f, value in fields:
        flag = f"--{f.name.replace('_', '-')}"
        text = f.metadata["help"] if value is None else f"{f.metadata['help']} (default: {value})"
        if isinstance(value, bool):
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=None, help=text)
        elif f.metadata["choices"]:
            parser.add_argument(flag, choices=f.metadata["choices"], default=None, help=text)
        else:
            parser.add_argument(flag, type=f.metadata["kind"], default=None, help=text)


def config_value_problem(f: dataclasses.Field, value: Any) -> str | None:
    """What is wrong with ``value`` for the :func:`option` field ``f``, checked as its command-line flag
    checks it (for values from a file: a saved config may have been edited), or None."""
    choices, kind = f.metadata["choices"], f.metadata["kind"]
    if choices and value not in choices:
        return f"{f.name} {value!r}: expected one of {list(choices)}"
    if isinstance(f.default, bool):
        return None if isinstance(value, bool) else f"{f.name} must be true or false, not {value!r}"
    if value is None or kind is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        return f"{f.name} {value!r} is not a {kind.__name__}"
    try:
        kind(str(value))
    except argparse.ArgumentTypeError as error:
        return f"{f.name}: {error}"
    return None

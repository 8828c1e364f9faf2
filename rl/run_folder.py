"""A training run's folder: what is in it, and writing it so that nothing is ever lost.

A run folder holds ``config.json`` (the settings), ``metrics.csv`` (one row per log call),
TensorBoard event files, ``best.pt`` and ``last.pt`` (agent checkpoints) and ``buffer.npz`` (the
replay buffer, for resuming). The rules:

* a new run never reuses a folder that holds a run: that is an error unless ``--overwrite`` says to
  start afresh (then the old run's files are deleted first);
* ``--resume`` checks the requested settings against the saved ones *before* writing anything, so a
  refused resume leaves the run resumable; metrics rows logged after the checkpoint it resumes from
  are dropped, so no row appears twice;
* every checkpoint and buffer write goes to a temporary file that is renamed over the old one, so a
  kill mid-save leaves the previous complete file.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import socket
import sys
from pathlib import Path

import numpy as np

from optics_twin.checkpoint_io import atomic_write
from optics_twin.errors import UsageError
from optics_twin.extras import installed

RUN_FILES = ("config.json", "metrics.csv", "best.pt", "last.pt", "buffer.npz", "learning_curve.png")
IDENTITY = (
    "beamline",
    "backend",
    "surrogate",
    "agent",
    "observe_dofs",
    "observe_moves",
    "randomize",
    "max_steps",
    "num_envs",
)
"""Settings a resumed run cannot change: they define the agent, its buffer or its environment."""
METRIC_FIELDS = [
    "step",
    "kind",
    "episodes",
    "return",
    "success",
    "final_wmae",
    "beam_lost",
    "coverage",
    "avg_k",
    "critic_loss",
    "actor_loss",
    "q",
    "updates",
    "seconds",
]


class RunLock:
    """``run.lock`` in a run folder: the pid and host of the one ``rl.train`` that uses it.

    A second trainer on the same folder (a resume, an ``--overwrite``) is refused while the holder runs;
    a lock whose process is gone (killed, the machine restarted) is stale and taken over, with a note.
    """

    def __init__(self, run_dir: Path):
        self.path = Path(run_dir) / "run.lock"
        self.held = False

    def _holder(self) -> tuple[int, str] | None:
        try:
            pid, host = self.path.read_text().split()[:2]
            return int(pid), host
        except (OSError, ValueError):
            return None

    def acquire(self) -> None:
        self.created = not self.path.parent.exists()  # a folder made only for the lock goes with it
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                holder = self._holder()
                if holder and holder[1] == socket.gethostname() and _alive(holder[0]):
                    raise UsageError(
                        f"{self.path.parent}: another rl.train (pid {holder[0]}) is using this run folder; "
                        "wait for it, or stop it"
                    ) from None
                if holder and holder[1] != socket.gethostname():
                    raise UsageError(
                        f"{self.path.parent}: locked by a process on {holder[1]} (pid {holder[0]}); remove "
                        f"{self.path} if that run is over"
                    ) from None
                print(f"note: {self.path} was left by a run that is gone; taking it over", file=sys.stderr)
                self.path.unlink(missing_ok=True)
                continue
            with os.fdopen(fd, "w") as handle:
                handle.write(f"{os.getpid()} {socket.gethostname()}\n")
            self.held = True
            return
        raise UsageError(f"{self.path}: cannot take the run folder's lock")

    def release(self) -> None:
        if self.held:
            self.path.unlink(missing_ok=True)
            self.held = False
            if self.created and not any(self.path.parent.iterdir()):
                self.path.parent.rmdir()

    def __enter__(self) -> RunLock:
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # it exists, owned by someone else
        return True
    return True


def holds_a_run(run_dir: Path) -> bool:
    return any((run_dir / name).exists() for name in RUN_FILES)


def prepare(run_dir: Path, config: dict, resume: bool, overwrite: bool, saved: dict | None = None) -> None:
    """Check the folder for a new or resumed run (:func:`check`), then write ``config.json`` (atomically, last)."""
    check(run_dir, config, resume, overwrite, saved)
    if not resume and holds_a_run(run_dir):
        for name in RUN_FILES:
            (run_dir / name).unlink(missing_ok=True)
        shutil.rmtree(run_dir / "tensorboard", ignore_errors=True)
    run_dir.mkdir(parents=True, exist_ok=True)
    atomic_write(run_dir / "config.json", lambda tmp: Path(tmp).write_text(json.dumps(config, indent=2)))


def check(run_dir: Path, config: dict, resume: bool, overwrite: bool, saved: dict | None = None) -> None:
    """Raise unless a new run may start in ``run_dir`` (or the run there may resume); writes nothing."""
    if resume:
        saved = saved or {}
        conflicts = {k: (saved.get(k), config.get(k)) for k in IDENTITY if saved.get(k) != config.get(k)}
        if conflicts:
            text = ", ".join(f"--{k.replace('_', '-')} {n!r} (the run has {o!r})" for k, (o, n) in conflicts.items())
            raise UsageError(f"--resume {run_dir}: cannot change {text}; start a new run instead")
        if not (run_dir / "last.pt").is_file() or not (run_dir / "buffer.npz").is_file():
            raise UsageError(f"--resume {run_dir}: no checkpoint to resume from yet (last.pt and buffer.npz)")
        if (run_dir / "metrics.csv").exists():
            metric_rows(run_dir / "metrics.csv")  # readable before anything is written
    elif holds_a_run(run_dir) and not overwrite:
        raise UsageError(
            f"{run_dir} already holds a training run: continue it with --resume {run_dir}, or start afresh "
            "there with --overwrite (which deletes it), or choose another --run-dir"
        )


MAX_METRICS_BYTES = 512 * 1024**2  # a run logs a few kB per 1 000 steps


def metric_rows(path: Path) -> list[dict]:
    """The rows of a run's ``metrics.csv`` that carry a step (others are dropped); a file that is not a CSV
    table of text (binary, a field beyond csv's limit, hundreds of MB) is a :class:`CheckpointError`."""
    from optics_twin.errors import CheckpointError

    if path.stat().st_size > MAX_METRICS_BYTES:
        raise CheckpointError(f"{path}: {path.stat().st_size / 1e6:.0f} MB is not a run's metrics table")
    try:
        with open(path, newline="", encoding="utf-8") as f:
            return [r for r in csv.DictReader(f) if (r.get("step") or "").isdigit()]
    except (csv.Error, UnicodeDecodeError, ValueError) as error:
        raise CheckpointError(
            f"{path}: not a metrics table this project writes ({str(error)[:100]}); move it aside to resume"
        ) from None


def save_buffer(path: Path, state: dict) -> None:
    """The replay buffer's arrays, written atomically."""

    def write(tmp):
        with open(tmp, "wb") as handle:
            np.savez(handle, **state)

    atomic_write(path, write)


class RunLog:
    """Metrics to ``metrics.csv``, one row per log call, and to TensorBoard where its extra is installed."""

    def __init__(self, run_dir: Path, resume_step: int | None = None):
        self.csv_path = run_dir / "metrics.csv"
        self.writer = None
        if installed("tensorboard"):
            from torch.utils.tensorboard import SummaryWriter

            self.writer = SummaryWriter(str(run_dir / "tensorboard"))
        else:
            print(
                "note: no TensorBoard event files (metrics.csv has all): pip install 'optics-twin[tensorboard]'",
                file=sys.stderr,
            )
        if resume_step is not None and self.csv_path.exists():
            self._truncate(resume_step)
        else:
            with open(self.csv_path, "w", newline="") as f:
                csv.writer(f).writerow(METRIC_FIELDS)

    def _truncate(self, step: int) -> None:
        """Keep only the rows logged up to the checkpoint being resumed (and a well-formed header)."""
        rows = [r for r in metric_rows(self.csv_path) if int(r["step"]) <= step]

        def write(tmp):
            with open(tmp, "w", newline="") as f:
                writer = csv.DictWriter(f, fieldnames=METRIC_FIELDS, extrasaction="ignore")
                writer.writeheader()
                writer.writerows(rows)

        atomic_write(self.csv_path, write)

    def log(self, step: int, kind: str, values: dict) -> None:
        with open(self.csv_path, "a", newline="") as f:
            csv.writer(f).writerow([step, kind] + [values.get(k, "") for k in METRIC_FIELDS[2:]])
        if self.writer is None:
            return
        for key, value in values.items():
            if isinstance(value, int | float) and np.isfinite(value):
                self.writer.add_scalar(f"{kind}/{key}", value, step)

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()

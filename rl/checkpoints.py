"""Agent checkpoints: everything needed to evaluate a policy, or to resume its training run; and the
manifest of the checkpoints the repository ships.

A checkpoint (``torch.save`` of a dict) holds the agent (actor, critic, targets, normaliser and
optimiser states), the training config, the beamline file's SHA-256 and path, the step and episode
counters, the replay buffer's position, the RNG states and the best evaluation so far. The replay
buffer's contents are saved beside it (``buffer.npz``) for resuming.

    python -m rl.checkpoints list              # the shipped agents and surrogates, with their roles
    python -m rl.checkpoints list --verify     # and check each file's SHA-256 and that it loads
    python -m rl.checkpoints export runs/RUN/best.pt OUT.pt

``checkpoints/manifest.yaml`` lists every checkpoint in the tree: its role, SHA-256, beamline file and
physics hash, the command that made it, the commit and date, and its held-out figures with their seeds.
"""

from __future__ import annotations

import dataclasses
import hashlib
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from optics_twin.checkpoint_io import check_same_beamline, read_checkpoint, require_keys, save_checkpoint
from optics_twin.errors import CheckpointError, OpticsTwinError, error_exit
from optics_twin.schema import BeamlineError
from rl.agents import DDPG, DDPGConfig

FORMAT = "optics-twin-agent/2"


def save(path: str | Path, agent: DDPG, config: dict, beamline, extra: dict) -> None:
    """Write an agent checkpoint atomically, with its content digest (:mod:`optics_twin.checkpoint_io`)."""
    save_checkpoint(
        path,
        {
            "format": FORMAT,
            "agent_kind": agent.agent,
            "in_dim": agent.in_dim,
            "n_actions": agent.n_actions,
            "agent": agent.state_dict(),
            "config": config,
            "beamline_sha256": beamline.sha256,
            "beamline_path": beamline.path,
            "dof_names": beamline.dof_names,
            **extra,
        },
    )


REQUIRED_KEYS = ("agent_kind", "in_dim", "n_actions", "agent", "config", "beamline_sha256", "beamline_path")


class AgentFields(BaseModel):
    """What an agent checkpoint holds besides the weights, each field's type and range (see :func:`load`)."""

    model_config = ConfigDict(extra="allow", strict=True)

    agent_kind: Literal["attention", "no-attention", "ddpg"]
    in_dim: int = Field(ge=1, le=100_000)
    n_actions: int = Field(ge=1, le=4096)
    agent: dict
    config: dict
    beamline_sha256: str = Field(pattern=r"^[0-9a-f]{64}$")
    beamline_path: str = Field(min_length=1, max_length=4096)
    dof_names: list[Annotated[str, Field(max_length=256)]] | None = Field(default=None, max_length=4096)
    step: int | None = Field(default=None, ge=0)
    episodes: int | None = Field(default=None, ge=0)
    updates: int | None = Field(default=None, ge=0)
    best: list[Annotated[float, Field(strict=False)]] | None = Field(default=None, min_length=2, max_length=2)
    policy_only: bool = False
    pair_id: str | None = Field(default=None, max_length=256)


def load(path: str | Path) -> dict:
    """A checked agent checkpoint: plain data, intact digest, finite weights (:func:`read_checkpoint`), then
    every field of :class:`AgentFields` and the training configuration as ``rl.train`` checks its options;
    a well-formed file with a wrong field is one line naming the file and the field."""
    saved = read_checkpoint(path, FORMAT, "agent")
    require_keys(path, saved, REQUIRED_KEYS, "agent")
    try:
        AgentFields.model_validate(saved)
    except ValidationError as error:
        first = error.errors()[0]
        where = ".".join(map(str, first["loc"])) or "(top level)"
        raise CheckpointError(f"{path}: agent checkpoint field {where}: {first['msg']}") from None
    if saved.get("dof_names") is not None and len(saved["dof_names"]) != saved["n_actions"]:
        raise CheckpointError(
            f"{path}: agent checkpoint field dof_names: {len(saved['dof_names'])} names for "
            f"{saved['n_actions']} actions"
        )
    from rl.train import config_from_dict  # rl.train saves checkpoints: imported here, when one is read

    config_from_dict(saved["config"], f"{path}: agent checkpoint field config", ignore_unknown=True)
    return saved


def load_agent(path: str | Path, device="cpu") -> tuple[DDPG, dict]:
    """The agent of a checkpoint (ready to ``act``) and the checkpoint dict."""
    saved = load(path)
    try:
        known = {f.name for f in dataclasses.fields(DDPGConfig)}
        ddpg = DDPGConfig(**{k: v for k, v in saved["config"]["ddpg"].items() if k in known})
        agent = DDPG(saved["agent_kind"], saved["in_dim"], saved["n_actions"], ddpg, device=device)
        agent.load_state_dict(saved["agent"])
    except (RuntimeError, ValueError, KeyError, TypeError, AttributeError) as error:
        detail = " ".join(str(error).split())[:200]  # torch's messages span lines: one line here
        raise CheckpointError(f"{path}: the agent checkpoint does not fit its networks ({detail})") from None
    normaliser = agent.normaliser
    if float(normaliser.count) < 0 or bool((normaliser.m2 < 0).any()):
        raise CheckpointError(f"{path}: agent checkpoint field agent.normaliser: a negative count or variance")
    return agent, saved


def trained_travel(saved: dict) -> float:
    """The motors' travel (a multiple of the DOF ranges) an agent checkpoint was trained with (``rl.train
    --travel``; 1 for runs before it): rl.evaluate, rl.benchmark and the sweeps' scores move it so."""
    return float(saved["config"].get("travel", 1.0))


def saved_path(path: str | None, checkpoint: str | Path, what: str) -> str | None:
    """A file a checkpoint names (its beamline, its surrogate), as a path that exists from here.

    Runs record these relative to the folder training ran in (the repository root). Where that does not
    resolve from the working directory, a checkpoint inside a repository's ``checkpoints/`` folder reads it
    relative to that repository; otherwise the error says which option gives it."""
    if path is None or Path(path).is_file() or Path(path).is_absolute():
        return path
    for parent in Path(checkpoint).resolve().parents:
        if parent.name == "checkpoints" and (parent.parent / path).is_file():
            return str(parent.parent / path)
    option = {"beamline": "--beamline", "paper goals": "--paper-goals"}.get(what, "--surrogate")
    raise CheckpointError(
        f"{checkpoint}: its {what} {path} is not there from {Path.cwd()} (run from the repository it was trained in, "
        f"or pass {option})"
    )


def check_agent_beamline(beamline, saved: dict, checkpoint: str | Path, allow_other: bool = False) -> None:
    """Raise unless the agent ``saved`` was trained on ``beamline``; with ``allow_other`` (a twin-trained
    agent on a machine, the sim-to-real case), only the DOFs must match, and a warning says so."""
    if not allow_other or beamline.matches(saved["beamline_sha256"]):
        check_same_beamline(beamline, saved, "agent")
        return
    if saved["dof_names"] != beamline.dof_names:
        raise CheckpointError(f"{checkpoint}: its DOFs are not {beamline.path}'s")
    print(f"warning: {beamline.path} is not the beamline the agent was trained on", file=sys.stderr)


def export_policy(source: str | Path, target: str | Path) -> dict:
    """Write a policy-only copy of a checkpoint (actor and normaliser, with all the metadata) for sharing.

    It evaluates and records episodes like the full checkpoint but cannot resume training.
    """
    if Path(target).suffix != ".pt":
        raise CheckpointError(f"{target}: an agent checkpoint is a .pt file")
    if Path(target).exists():
        same = Path(source).exists() and Path(target).resolve() == Path(source).resolve()
        raise CheckpointError(
            f"{target}: {'is the checkpoint being exported' if same else 'exists'}; export to a new file"
        )
    if not Path(target).resolve().parent.is_dir():
        raise CheckpointError(f"{target}: its folder {Path(target).parent} is not a folder that exists")
    _, saved = load_agent(source)  # every field and the networks checked: an export is a file that loads
    slim = {**saved, "agent": {k: saved["agent"][k] for k in DDPG.POLICY}, "policy_only": True}
    for key in ("rng", "torch_rng"):
        slim.pop(key, None)
    return save_checkpoint(target, slim)


REPO = Path(__file__).resolve().parents[1]
MANIFEST = REPO / "checkpoints" / "manifest.yaml"
MANIFEST_FIELDS = ("name", "kind", "file", "role", "sha256", "beamline", "beamline_sha256", "command", "commit", "date")


@dataclass(frozen=True)
class Artefact:
    """One shipped checkpoint as the manifest describes it; ``file`` and ``beamline`` are relative to the
    repository root; ``held_out`` is what it scored on data or pairs it never saw, with the seeds."""

    name: str
    kind: str  # "agent" or "surrogate"
    file: str
    role: str
    sha256: str
    beamline: str
    beamline_sha256: str
    command: str
    commit: str
    date: str
    held_out: dict

    @property
    def path(self) -> Path:
        return REPO / self.file


def read_manifest(path: str | Path = MANIFEST) -> list[Artefact]:
    """The manifest's entries, each checked for its fields (a wrong one is a :class:`CheckpointError`)."""
    from optics_twin.schema import read_yaml

    try:
        raw, _ = read_yaml(path, "manifest")
    except BeamlineError as error:
        raise CheckpointError(str(error)) from None
    entries = raw.get("checkpoints") if isinstance(raw, dict) else None
    if not isinstance(entries, list):
        raise CheckpointError(f"{path}: expected a mapping with a list 'checkpoints'")
    artefacts = []
    for i, entry in enumerate(entries):
        where = f"{path}: checkpoints[{i}]"
        if not isinstance(entry, dict):
            raise CheckpointError(f"{where}: expected a mapping")
        for field in MANIFEST_FIELDS:
            if not isinstance(entry.get(field), str) or not entry[field]:
                raise CheckpointError(f"{where}: '{field}' must be a non-empty string")
        if entry["kind"] not in ("agent", "surrogate"):
            raise CheckpointError(f"{where}: 'kind' must be agent or surrogate, not {entry['kind']!r}")
        if not isinstance(entry.get("held_out"), dict):
            raise CheckpointError(f"{where}: 'held_out' must be a mapping (the figures and their seeds)")
        artefacts.append(Artefact(**{f: entry[f] for f in MANIFEST_FIELDS}, held_out=entry["held_out"]))
    names = [a.name for a in artefacts]
    if len(set(names)) != len(names):
        raise CheckpointError(f"{path}: a name is listed twice")
    return artefacts


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file's bytes (the manifest's ``sha256``; ``sha256sum`` gives the same)."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def verify(artefact: Artefact) -> None:
    """Raise :class:`CheckpointError` unless the file is there with its recorded SHA-256, loads with its
    own loader (content digest and fields checked) and was made for the recorded beamline file."""
    from optics_twin.beamline import load as load_beamline

    if not artefact.path.is_file():
        raise CheckpointError(f"{artefact.file}: listed in the manifest but not in the tree")
    actual = file_sha256(artefact.path)
    if actual != artefact.sha256:
        raise CheckpointError(f"{artefact.file}: SHA-256 {actual[:12]}, the manifest says {artefact.sha256[:12]}")
    if artefact.kind == "agent":
        saved = load(artefact.path)
    else:
        from optics_twin import surrogate

        saved = surrogate.load(artefact.path).checkpoint
    if saved["beamline_sha256"] != artefact.beamline_sha256:
        raise CheckpointError(
            f"{artefact.file}: made for beamline hash {saved['beamline_sha256'][:12]}, not the manifest's"
        )
    beamline = load_beamline(REPO / artefact.beamline)
    if not beamline.matches(artefact.beamline_sha256):
        raise CheckpointError(f"{artefact.file}: {artefact.beamline}'s physics changed since it was made")


def _held_out_summary(held_out: dict) -> str:
    if "coverage" in held_out:  # an agent: coverage per epsilon within max_steps
        cover = held_out["coverage"]
        return "cov " + " / ".join(f"{cover[e]:.3f}" for e in sorted(cover)) + f" at eps {'/'.join(sorted(cover))}"
    if "wmae_mean_mm" in held_out:
        return f"WMAE {held_out['wmae_mean_mm']:.4f} mm"
    return ""


def print_manifest(artefacts: list[Artefact], verified: bool) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    table = Table(title="checkpoints/manifest.yaml" + (" (every file verified)" if verified else ""))
    for column in ("name", "role", "beamline", "held out", "made", "MB"):
        table.add_column(column)
    for a in artefacts:
        size = a.path.stat().st_size / 1e6 if a.path.is_file() else float("nan")
        made = f"{a.date} {a.commit}"
        table.add_row(
            *(escape(x) for x in (a.name, a.role, a.beamline, _held_out_summary(a.held_out), made)), f"{size:.1f}"
        )
    Console(width=160).print(table)
    print(
        "each entry's command, SHA-256 and full figures: checkpoints/manifest.yaml; an older checkpoint: "
        "checkpoints/README.md"
    )


def main(argv=None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="python -m rl.checkpoints", description="The shipped checkpoints; export.")
    commands = parser.add_subparsers(dest="command", required=True)
    listing = commands.add_parser("list", help="print the manifest of shipped checkpoints as a table")
    listing.add_argument("--verify", action="store_true", help="also check every file's SHA-256 and that it loads")
    export = commands.add_parser("export", help="write a policy-only copy of a run's checkpoint")
    export.add_argument("source")
    export.add_argument("target")
    args = parser.parse_args(argv)
    try:
        if args.command == "list":
            artefacts = read_manifest()
            if args.verify:
                for artefact in artefacts:
                    verify(artefact)
            print_manifest(artefacts, args.verify)
            return 0
        export_policy(args.source, args.target)
    except OpticsTwinError as error:
        return error_exit(error)
    print(f"wrote {args.target} ({Path(args.target).stat().st_size / 1e6:.1f} MB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

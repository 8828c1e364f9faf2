"""Agent checkpoints: everything needed to evaluate a policy, or to resume its training run.

A checkpoint (``torch.save`` of a dict) holds the agent (actor, critic, targets, normaliser and
optimiser states), the training config, the beamline file's SHA-256 and path, the step and episode
counters, the replay buffer's position, the RNG states and the best evaluation so far. The replay
buffer's contents are saved beside it (``buffer.npz``) for resuming.
"""

from __future__ import annotations

import sys
from pathlib import Path

from optics_twin.checkpoint_io import check_same_beamline, read_checkpoint, require_keys, save_checkpoint
from optics_twin.errors import OpticsTwinError, error_exit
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


def load(path: str | Path) -> dict:
    """A checked agent checkpoint (plain data, intact digest, finite weights, the keys an agent needs)."""
    saved = read_checkpoint(path, FORMAT, "agent")
    require_keys(path, saved, REQUIRED_KEYS, "agent")
    return saved


def load_agent(path: str | Path, device="cpu") -> tuple[DDPG, dict]:
    """The agent of a checkpoint (ready to ``act``) and the checkpoint dict."""
    saved = load(path)
    try:
        ddpg = DDPGConfig(**saved["config"]["ddpg"])
        agent = DDPG(saved["agent_kind"], saved["in_dim"], saved["n_actions"], ddpg, device=device)
        agent.load_state_dict(saved["agent"])
    except (RuntimeError, ValueError, KeyError, TypeError) as error:
        raise BeamlineError(f"{path}: the agent checkpoint does not fit its networks ({str(error)[:200]})") from None
    return agent, saved


def check_agent_beamline(beamline, saved: dict, checkpoint: str | Path, allow_other: bool = False) -> None:
    """Raise unless the agent ``saved`` was trained on ``beamline``; with ``allow_other`` (a twin-trained
    agent on a machine, the sim-to-real case), only the DOFs must match, and a warning says so."""
    if not allow_other or beamline.matches(saved["beamline_sha256"]):
        check_same_beamline(beamline, saved, "agent")
        return
    if saved["dof_names"] != beamline.dof_names:
        raise BeamlineError(f"{checkpoint}: its DOFs are not {beamline.path}'s")
    print(f"warning: {beamline.path} is not the beamline the agent was trained on", file=sys.stderr)


def export_policy(source: str | Path, target: str | Path) -> dict:
    """Write a policy-only copy of a checkpoint (actor and normaliser, with all the metadata) for sharing.

    It evaluates and records episodes like the full checkpoint but cannot resume training.
    """
    saved = load(source)
    slim = {**saved, "agent": {k: saved["agent"][k] for k in ("actor", "normaliser")}, "policy_only": True}
    for key in ("rng", "torch_rng"):
        slim.pop(key, None)
    return save_checkpoint(target, slim)


def main(argv=None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="python -m rl.checkpoints", description="Export a policy-only checkpoint.")
    parser.add_argument("command", choices=["export"])
    parser.add_argument("source")
    parser.add_argument("target")
    args = parser.parse_args(argv)
    try:
        export_policy(args.source, args.target)
    except OpticsTwinError as error:
        return error_exit(error)
    print(f"wrote {args.target} ({Path(args.target).stat().st_size / 1e6:.1f} MB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""One way to make an aligner by name, for every command line, recording and plan that runs one."""

from __future__ import annotations

from optics_twin.beamline import Beamline
from optics_twin.errors import UsageError
from rl.aligners.model_based import JacobianAligner, ModelAligner
from rl.aligners.policy import PolicyAligner, PolicyView

ALIGNER_METHODS = ("gradient", "lm-broyden", "agent")
"""The aligners by name: the model-based one (the twin's Jacobian, LM and online correction), the
practitioner's LM + Broyden on the nominal Jacobian, and a trained agent (a checkpoint)."""


def make_aligner(
    method: str,
    model: Beamline,
    agent: str | None = None,
    machine: Beamline | None = None,
    allow_other: bool = False,
):
    """The aligner ``method`` (one of :data:`ALIGNER_METHODS`).

    Args:
        model: the beamline the model-based aligners plan with.
        agent: the agent's checkpoint (``method="agent"`` only).
        machine: the beamline the agent must have been trained on (default ``model``); with
            ``allow_other`` only its DOFs must match (a twin-trained agent on a machine).
    """
    if method == "gradient":
        return ModelAligner(model)
    if method == "lm-broyden":
        return JacobianAligner(model)
    if method != "agent":
        raise UsageError(f"unknown aligner {method!r}; choose one of {', '.join(ALIGNER_METHODS)}")
    if not agent:
        raise UsageError("the agent method needs its checkpoint (--agent CHECKPOINT)")
    from rl.checkpoints import check_agent_beamline, load_agent

    policy, saved = load_agent(agent)
    check_agent_beamline(machine or model, saved, agent, allow_other)
    return PolicyAligner(policy, PolicyView.of(saved["config"]), name=f"agent {saved['agent_kind']}")

"""Aligners: anything that, given the measured spot, the motor positions and the target, chooses the next
move. The learned agents (:class:`PolicyAligner`) and the model-based ones (:class:`ModelAligner`,
:class:`JacobianAligner`) share one protocol (:class:`Aligner`) and one episode loop
(:func:`run_aligner`), and any of them can be wrapped in a :class:`SensorGuard` that vets its moves
with a model before the machine makes them, so the benchmark, the evaluation, the recordings and the Bluesky plan drive
any of them the same way."""

from rl.aligners.base import Aligner, EpisodeResult, run_aligner
from rl.aligners.factory import ALIGNER_METHODS, make_aligner
from rl.aligners.guard import SensorGuard
from rl.aligners.model_based import JacobianAligner, ModelAligner, model_jacobian
from rl.aligners.policy import PolicyAligner, policy_input

__all__ = [
    "ALIGNER_METHODS",
    "Aligner",
    "EpisodeResult",
    "JacobianAligner",
    "ModelAligner",
    "PolicyAligner",
    "SensorGuard",
    "make_aligner",
    "model_jacobian",
    "policy_input",
    "run_aligner",
]

"""optics-twin: a ray-tracing digital twin of optical beamlines.

``optics_twin.load("beamlines/system1.yaml")`` returns a :class:`Beamline` whose ``state(dofs)``
maps DOF offsets (mm, degrees) to the detector spot ``[cx, cy, a, b]`` (mm) and a beam-arrived mask.
"""

from importlib.metadata import PackageNotFoundError, version

from optics_twin.beamline import Beamline, Dof, Scene, Spot, load
from optics_twin.schema import BeamlineError

__all__ = ["Beamline", "BeamlineError", "Dof", "Scene", "Spot", "load"]
try:
    __version__ = version("optics-twin")  # one source: the git tag, through setuptools-scm at install
except PackageNotFoundError:  # imported from a source tree that was never installed
    __version__ = "0+unknown"


def _register_environments() -> None:
    """Make ``gymnasium.make("optics_twin/BeamlineAlign-v0", beamline=...)`` work after ``import optics_twin``,
    and ``gymnasium.make("optics_twin:optics_twin/BeamlineAlign-v0", ...)`` without it (gymnasium imports
    the module named before the colon; gymnasium 1.x has no plugin entry points to do it otherwise).

    ``gymnasium.make`` returns the environment itself, with no wrappers: gymnasium 1.x wrappers do not
    forward ``compute_reward``, which goal-conditioned learners (SB3's HER, its ``check_env``) call on the
    env they are given. The environment checks its own call order (step before reset is an error) and is
    checked against gymnasium's and SB3's checkers in the tests; its episodes end (truncate) after the
    task's ``max_steps``.
    """
    import gymnasium

    if "optics_twin/BeamlineAlign-v0" not in gymnasium.registry:
        gymnasium.register(
            id="optics_twin/BeamlineAlign-v0",
            entry_point="rl.env:BeamlineAlign",
            vector_entry_point="rl.env:BeamlineAlignVector",
            order_enforce=False,
            disable_env_checker=True,
        )


_register_environments()

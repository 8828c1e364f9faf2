"""Agent checkpoints that pass the integrity check but hold a wrong field, generated field by field from a shipped
one (wrong type, out of range, missing, huge, nested, a negative variance), through every command that reads an
agent: each is one line naming the file and the field, exit 2, no traceback."""

import sys

import pytest
import torch

from optics_twin.checkpoint_io import DIGEST_KEY, content_digest
from tests.conftest import REPO, SYSTEM1, each_says_in_one_line

AGENT = REPO / "checkpoints" / "agents" / "system1_agent.pt"


def nested(depth):
    value = {}
    for _ in range(depth):
        value = {"x": value}
    return value


def set_config(field, value):
    def edit(saved):
        saved["config"][field] = value

    return edit


def set_ddpg(field, value):
    def edit(saved):
        saved["config"]["ddpg"][field] = value

    return edit


def set_top(field, value):
    def edit(saved):
        saved[field] = value

    return edit


def drop(field):
    def edit(saved):
        del saved[field]

    return edit


def negative_variance(saved):
    saved["agent"]["normaliser"]["m2"] = -torch.ones_like(saved["agent"]["normaliser"]["m2"])


def wrong_shape(saved):
    key = next(iter(saved["agent"]["actor"]))
    saved["agent"]["actor"][key] = torch.zeros(3, 3)


def text_weights(saved):
    saved["agent"]["actor"] = "weights"


WRONG = [
    ("agent_kind is not an actor", set_top("agent_kind", "transformer"), "agent_kind"),
    ("agent_kind of the wrong type", set_top("agent_kind", 5), "agent_kind"),
    ("agent_kind missing", drop("agent_kind"), "lacks agent_kind"),
    ("in_dim as text", set_top("in_dim", "16"), "in_dim"),
    ("in_dim negative", set_top("in_dim", -1), "in_dim"),
    ("in_dim huge", set_top("in_dim", 10**12), "in_dim"),
    ("n_actions a float", set_top("n_actions", 12.0), "n_actions"),
    ("n_actions against the DOF names", set_top("n_actions", 13), "dof_names"),
    ("dof_names not a list", set_top("dof_names", "m1.x"), "dof_names"),
    ("beamline_sha256 not a digest", set_top("beamline_sha256", "abc"), "beamline_sha256"),
    ("beamline_sha256 a number", set_top("beamline_sha256", 5), "beamline_sha256"),
    ("beamline_path empty", set_top("beamline_path", ""), "beamline_path"),
    ("step negative", set_top("step", -5), "step"),
    ("best not a pair", set_top("best", [1.0]), "best"),
    ("policy_only as text", set_top("policy_only", "yes"), "policy_only"),
    ("config not a dict", set_top("config", 5), "config"),
    ("config.ddpg not a dict", set_config("ddpg", "x"), "ddpg"),
    ("hidden huge", set_ddpg("hidden", 10**9), "hidden"),
    ("hidden as text", set_ddpg("hidden", "abc"), "hidden"),
    ("gamma NaN", set_ddpg("gamma", float("nan")), "gamma"),
    ("num_envs 0", set_config("num_envs", 0), "num_envs"),
    ("agent an empty dict", set_top("agent", {}), "does not fit"),
    ("actor weights as text", text_weights, "does not fit"),
    ("a weight of the wrong shape", wrong_shape, "does not fit"),
    ("a negative variance in the normaliser", negative_variance, "normaliser"),
    ("a value nested 5000 deep", set_top("notes", nested(5000)), "nests its data deeper"),
]


def write_variant(path, edit):
    saved = torch.load(AGENT, weights_only=True)
    edit(saved)
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(20000)  # the test's own digest of the deeply nested variant
    try:
        saved[DIGEST_KEY] = content_digest(saved)  # the integrity check passes: only the field is wrong
        torch.save(saved, path)
    finally:
        sys.setrecursionlimit(limit)


def commands(checkpoint, tmp_path):
    from rl.align import main as align
    from rl.bluesky_demo import main as bluesky_demo
    from rl.checkpoints import main as checkpoints
    from rl.evaluate import main as evaluate

    return {
        "rl.evaluate": lambda: evaluate([checkpoint, "--episodes", "1", "--out", str(tmp_path / "e.csv")]),
        "rl.checkpoints export": lambda: checkpoints(["export", checkpoint, str(tmp_path / "out.pt")]),
        "rl.align": lambda: align(["--beamline", str(SYSTEM1), "--method", "agent", "--agent", checkpoint]),
        "rl.bluesky_demo": lambda: bluesky_demo([str(SYSTEM1), "--agent", checkpoint, "--camera", "exact", "--quiet"]),
    }


def test_the_shipped_agent_passes_every_command_the_variants_go_through(tmp_path, capsys):
    for name, run in commands(str(AGENT), tmp_path).items():
        assert run() in (0, 1), name  # 1: an episode not aligned; never 2 on a good file


@pytest.mark.slow
@pytest.mark.parametrize("what, edit, says", WRONG, ids=[w[0] for w in WRONG])
def test_a_well_formed_checkpoint_with_a_wrong_field_is_one_line_from_every_command(what, edit, says, tmp_path, capsys):
    checkpoint = tmp_path / "agent.pt"
    write_variant(checkpoint, edit)
    each_says_in_one_line(commands(str(checkpoint), tmp_path), what, says, checkpoint, capsys)


SURROGATE = REPO / "checkpoints" / "surrogates" / "system1_twin.pt"

WRONG_SURROGATES = [
    ("dof_names a string", set_top("dof_names", "m1.x"), "dof_names"),
    ("dof_names too few", set_top("dof_names", ["m1.x"]), "dof_low"),
    ("dof_low as a list", set_top("dof_low", [0.0] * 12), "dof_low"),
    ("dof_high of the wrong shape", set_top("dof_high", torch.ones(3)), "dof_high"),
    ("dof_high below dof_low", set_top("dof_high", -torch.ones(12)), "dof_high"),
    ("state_std zero", set_top("state_std", torch.zeros(4)), "state_std"),
    ("state_mean integers", set_top("state_mean", torch.zeros(4, dtype=torch.int64)), "state_mean"),
    ("beamline_sha256 short", set_top("beamline_sha256", "ff21"), "beamline_sha256"),
    ("state_dict text", set_top("state_dict", "weights"), "state_dict"),
    (
        "a weight of the wrong shape",
        lambda s: s["state_dict"].update(**{next(iter(s["state_dict"])): torch.zeros(2)}),
        "does not fit",
    ),
]


@pytest.mark.slow
@pytest.mark.parametrize("what, edit, says", WRONG_SURROGATES, ids=[w[0] for w in WRONG_SURROGATES])
def test_a_well_formed_surrogate_with_a_wrong_field_is_one_line(what, edit, says, tmp_path, capsys):
    from optics_twin.surrogate import main as surrogate
    from rl.align import main as align

    checkpoint = tmp_path / "surrogate.pt"
    saved = torch.load(SURROGATE, weights_only=True)
    edit(saved)
    saved[DIGEST_KEY] = content_digest(saved)
    torch.save(saved, checkpoint)
    runs = {
        "surrogate report": lambda: surrogate(["report", str(checkpoint)]),
        "rl.align": lambda: align(
            ["--beamline", str(SYSTEM1), "--backend", "surrogate", "--surrogate", str(checkpoint)]
        ),
    }
    each_says_in_one_line(runs, what, says, checkpoint, capsys)

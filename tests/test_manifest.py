"""The shipped checkpoints are exactly the manifest's, each with its recorded hash, loadable, made for its beamline."""

import pytest

from optics_twin.errors import CheckpointError
from rl.checkpoints import MANIFEST, Artefact, file_sha256, main, read_manifest, verify
from tests.conftest import REPO

ARTEFACTS = read_manifest()


def test_every_checkpoint_in_the_tree_is_in_the_manifest_and_the_set_stays_small():
    in_tree = {str(p.relative_to(REPO)) for p in (REPO / "checkpoints").rglob("*.pt")}
    listed = {a.file for a in ARTEFACTS}
    assert in_tree == listed, f"not in the manifest: {sorted(in_tree - listed)}; missing: {sorted(listed - in_tree)}"
    assert len(ARTEFACTS) <= 15
    assert sum(a.path.stat().st_size for a in ARTEFACTS) <= 15e6


@pytest.mark.parametrize("artefact", ARTEFACTS, ids=[a.name for a in ARTEFACTS])
def test_each_loads_with_its_recorded_hash_for_its_beamline(artefact):
    verify(artefact)
    assert artefact.name in artefact.file and artefact.role and artefact.command.startswith("python -m ")
    if artefact.kind == "agent":
        held = artefact.held_out
        assert held["pairs"] > 0 and "pair_seed" in held and "training_seed" in held
        assert set(held["coverage"]) == {"0.05", "0.1"}


def test_a_changed_file_or_a_wrong_entry_is_refused(tmp_path):
    good = ARTEFACTS[0]
    copy = tmp_path / "agent.pt"
    copy.write_bytes(good.path.read_bytes() + b"\0")
    tampered = Artefact(**{**good.__dict__, "file": str(copy)})
    with pytest.raises(CheckpointError, match="SHA-256"):
        verify(tampered)
    assert file_sha256(good.path) == good.sha256
    bad = tmp_path / "manifest.yaml"
    bad.write_text(MANIFEST.read_text().replace("kind: agent", "kind: [agent]", 1))
    with pytest.raises(CheckpointError, match=r"checkpoints\[0\]: 'kind'"):
        read_manifest(bad)


def test_list_prints_every_name(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert all(a.name[:20] in out for a in ARTEFACTS)

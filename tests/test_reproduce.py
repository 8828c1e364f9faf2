"""Every committed table has one command in benchmarks.reproduce, and the command is one its module accepts."""

import importlib
import shlex

import pytest

from benchmarks.reproduce import TABLES, command, main
from rl.checkpoints import read_manifest
from tests.conftest import REPO

SHIPPED = {a.file for a in read_manifest()}


@pytest.mark.parametrize("name", list(TABLES))
def test_each_table_is_committed_and_its_commands_parse(name, tmp_path):
    table = TABLES[name]
    assert (REPO / "results" / table.folder).is_dir(), f"results/{table.folder} is not committed"
    module = importlib.import_module(table.module)
    for quick in (False, True):
        _, args = command(name, quick, tmp_path)
        module.build_parser().parse_args(args)  # exits (SystemExit) on an option the module does not have
        for arg in args:
            path = arg.split("=", 1)[-1]
            if path.startswith("checkpoints/"):
                assert path in SHIPPED, f"{name}: {path} is not a shipped checkpoint"
            if path.startswith(("beamlines/", "data/", "checkpoints/")):
                assert (REPO / path).is_file(), f"{name}: {path} is not in the repository"


def test_every_result_folder_has_a_command():
    folders = {t.folder.split("/")[0] for t in TABLES.values()} | {t.folder for t in TABLES.values()}
    top = {p.name for p in (REPO / "results").iterdir() if p.is_dir()}
    assert top <= folders, f"no command for results/{sorted(top - folders)}"
    transfer = {f"transfer/{p.name}" for p in (REPO / "results" / "transfer").iterdir() if p.is_dir()}
    assert transfer <= folders, f"no command for results/{sorted(transfer - folders)}"


def test_list_dry_run_and_a_quick_table(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(REPO)
    assert main(["list"]) == 0
    listed = capsys.readouterr().out
    assert all(name in listed for name in TABLES)
    assert main(["headline", "--dry-run", "--out", str(tmp_path)]) == 0
    printed = shlex.split(capsys.readouterr().out.splitlines()[0])
    assert printed[:3] == ["python", "-m", "benchmarks.headline"] and str(tmp_path) in printed
    assert main(["headline", "--into-results", "--quick"]) == 2
    assert main(["model-based-system1", "--quick", "--out", str(tmp_path / "q")]) == 0
    assert (tmp_path / "q" / "table.md").is_file()


def test_every_table1_prints_the_papers_figures_beside_ours(tmp_path, monkeypatch):
    """A Table 1 on a variant of the paper's beamline (system1_paper_moves.yaml) still names the system whose
    published figures it is compared with, and its committed table prints them."""
    import optics_twin
    from rl.benchmark import build_parser, read_paper_figures

    monkeypatch.chdir(REPO)
    tables = {name: t for name, t in TABLES.items() if t.folder.startswith("table1_")}
    assert len(tables) >= 5
    for name, table in tables.items():
        _, args = command(name, False, tmp_path)
        parsed = build_parser().parse_args(args)
        system = parsed.paper_system or optics_twin.load(parsed.beamline).name
        assert read_paper_figures(REPO / parsed.paper_figures, system), f"{name}: no paper figures for {system}"
        assert "*paper " in (REPO / "results" / table.folder / "table.md").read_text(), name


def test_regenerating_a_table_passes_overwrite_to_the_subcommand_that_takes_it():
    # rl.transfer's --overwrite is its matrix subcommand's, not the top-level parser's
    from benchmarks.reproduce import takes_overwrite
    from rl.transfer import build_parser as transfer_parser

    for name in ("transfer-system1-model-based", "model-based-system1"):
        module, args = command(name, False, REPO / "results" / TABLES[name].folder)
        assert takes_overwrite(importlib.import_module(module).build_parser(), args), name
    assert not takes_overwrite(transfer_parser(), ["judges", "--system", "system1"])

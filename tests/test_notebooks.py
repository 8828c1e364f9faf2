"""Every notebook runs top to bottom (small settings, OPTICS_TWIN_NOTEBOOK_SMALL=1) and is committed
with its outputs cleared, so the docs they are cannot rot."""

import os

import nbformat
import pytest
from nbclient import NotebookClient

from tests.conftest import REPO

pytestmark = pytest.mark.slow  # the inner loop is pytest -m "not slow"

NOTEBOOKS = sorted((REPO / "notebooks").glob("*.ipynb"))


def test_there_are_four_notebooks():
    assert [p.name[:2] for p in NOTEBOOKS] == ["01", "02", "03", "04"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_is_committed_without_outputs(path):
    book = nbformat.read(path, as_version=4)
    assert all(not cell.get("outputs") for cell in book.cells if cell.cell_type == "code")


def execute(path):
    """Run a notebook in a fresh kernel; a kernel that fails to start (seen once under load) gets one retry."""
    for attempt in range(2):
        book = nbformat.read(path, as_version=4)
        client = NotebookClient(
            book,
            timeout=600,
            startup_timeout=180,
            kernel_name="python3",
            resources={"metadata": {"path": str(path.parent)}},
        )
        try:
            client.execute(env=dict(os.environ))
            return book
        except (RuntimeError, AttributeError) as error:  # kernel start-up failures, not cell errors
            if attempt == 1 or "kernel" not in str(error).lower() and "cleanup" not in str(error):
                raise
    return book


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs_top_to_bottom_and_shows_its_figures(path, monkeypatch):
    monkeypatch.setenv("OPTICS_TWIN_NOTEBOOK_SMALL", "1")
    monkeypatch.setenv("TQDM_DISABLE", "1")
    monkeypatch.delenv("MPLBACKEND", raising=False)  # the notebook's own inline backend, as a user has it
    book = execute(path)
    outputs = [o for cell in book.cells for o in cell.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert images, f"{path.name} drew no figure: did an import switch matplotlib to a non-interactive backend?"

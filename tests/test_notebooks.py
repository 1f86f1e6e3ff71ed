"""The notebooks are stored without outputs and run from top to bottom without an error (about 5 s each here)."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="module")
def nbformat():
    """nbformat, imported by the tests that read a notebook, not at collection (the import takes seconds, through
    jsonschema, in every worker of the fast tier, which runs none of these tests)."""
    return pytest.importorskip("nbformat")


@pytest.fixture(scope="module")
def nbclient():
    return pytest.importorskip("nbclient")


NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))


def test_there_are_three_stories():
    assert [p.name for p in NOTEBOOKS] == ["01_paper_step_by_step.ipynb", "02_design_space.ipynb",
                                           "03_urdf_arm.ipynb"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_stored_without_outputs(path, nbformat):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(not c.outputs and c.execution_count is None for c in code)
    # a story: it opens with a question and ends with what the last result shows
    assert nb.cells[0].cell_type == "markdown" and "**Question.**" in nb.cells[0].source
    assert nb.cells[-1].cell_type == "markdown"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs(path, monkeypatch, nbformat, nbclient):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=120, kernel_name="python3",
                                     resources={"metadata": {"path": str(path.parent)}})
    client.execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
    assert not errors, errors
    images = sum("image/png" in o.get("data", {}) for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert images >= 2, "a story needs its figures"

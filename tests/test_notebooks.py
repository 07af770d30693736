"""The notebooks run top to bottom (small parameters), and are stored without outputs."""

from __future__ import annotations

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"

#: The parameters cell of each notebook, as the tests run it.
SMALL = {
    "01_quick_start.ipynb": "HUNTS = 200\nSEED = 0",
    "02_paper_reproduced.ipynb": "QUICK = True\nJOBS = 1\nOUT = {out!r}",
    "03_gap_analysis.ipynb": (
        "SIZES = (4, 6)\nTRIALS = 3\nHARD_TRIALS = 1\nTIME_LIMIT = 0.5\nJOBS = 1"
    ),
}


def test_every_notebook_is_listed_here():
    """A new notebook must get its small parameters in SMALL (so that CI runs it)."""
    assert sorted(p.name for p in NOTEBOOKS.glob("*.ipynb")) == sorted(SMALL)


@pytest.mark.parametrize("name", sorted(SMALL))
def test_notebook_is_stored_without_outputs(name):
    """Outputs and execution counts are stripped in git."""
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, name


@pytest.mark.parametrize("name", sorted(SMALL))
def test_notebook_runs_with_small_parameters(name, tmp_path):
    """Replace the cell tagged 'parameters' and execute every cell; no cell may fail."""
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    tagged = [c for c in nb.cells if "parameters" in c.metadata.get("tags", [])]
    assert len(tagged) == 1, f"{name} needs exactly one cell tagged 'parameters'"
    tagged[0].source = SMALL[name].format(out=str(tmp_path / "out"))
    client = nbclient.NotebookClient(
        nb, timeout=300, kernel_name="python3",
        resources={"metadata": {"path": str(NOTEBOOKS)}},
    )
    client.execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
              if o.output_type == "error"]
    assert not errors
    assert any(c.outputs for c in nb.cells if c.cell_type == "code")

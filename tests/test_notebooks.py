"""Every notebook in notebooks/ runs top to bottom, and is stored without outputs.

The kernel is the ``python3`` kernel spec; jupyter_client starts it with the interpreter that
runs the tests (it replaces the spec's ``python`` with sys.executable), so the notebooks see
the installed wmm. A failing cell (the notebooks assert their key results) fails the test.
"""

from __future__ import annotations

from pathlib import Path

import nbclient
import nbformat
import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))


def test_there_are_notebooks() -> None:
    assert "01_reproduce_paper.ipynb" in {p.name for p in NOTEBOOKS}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_is_stored_without_outputs(path: Path) -> None:
    notebook = nbformat.read(path, as_version=4)
    nbformat.validate(notebook)
    for cell in notebook.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, cell.source[:60]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_executes(path: Path, tmp_path: Path) -> None:
    notebook = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(notebook, kernel_name="python3", timeout=600,
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    code = [cell for cell in notebook.cells if cell.cell_type == "code"]
    assert code and all(cell.execution_count is not None for cell in code)
    errors = [o for cell in code for o in cell.outputs if o.output_type == "error"]
    assert errors == []
    replays = [o for cell in code for o in cell.outputs if "srcdoc=" in
               o.get("data", {}).get("text/html", "")]
    assert len(replays) == 1  # the 3-D replay is shown inline


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_uses_the_python_api_and_orders_its_headings(path: Path) -> None:
    """No shelling out to the command line; one title, then sections 1, 2, 3, ... in order."""
    notebook = nbformat.read(path, as_version=4)
    code = "\n".join(cell.source for cell in notebook.cells if cell.cell_type == "code")
    assert "wmm.cli" not in code and "rmtree" not in code
    headings = [line for cell in notebook.cells if cell.cell_type == "markdown"
                for line in cell.source.splitlines() if line.startswith("#")]
    assert headings[0].startswith("# ") and not any(h.startswith("# ") for h in headings[1:])
    numbers = [int(h.split()[1].rstrip(".")) for h in headings if h.startswith("## ")]
    assert numbers == list(range(1, len(numbers) + 1)), headings

"""docs/python.ipynb runs headlessly, top to bottom, and draws its figure
(it also checks the paper's claims for the run in its last cell)."""

from __future__ import annotations

import os
from pathlib import Path

import nbformat
from conftest import REPO
from nbclient import NotebookClient


def test_the_example_notebook_runs(tmp_path: Path, monkeypatch) -> None:
    shots = os.environ.get("SCENTSWARM_SCREENSHOTS")
    # Absolute: the notebook's kernel runs in tmp_path.
    figure = (Path(shots) / "python-notebook.png" if shots else tmp_path / "figure.png").resolve()
    figure.parent.mkdir(parents=True, exist_ok=True)
    monkeypatch.setenv("SCENTSWARM_NOTEBOOK_FIGURE", str(figure))
    nb = nbformat.read(REPO / "docs" / "python.ipynb", as_version=4)
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    assert figure.stat().st_size > 50_000
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert "smoothed (Python)" in text and "within 2 m" in text

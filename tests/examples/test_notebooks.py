"""The notebooks of notebooks/: committed without outputs, and each runs top to bottom in
a fresh kernel (nbclient, with a timeout) with its own assertions passing and the outputs
the manual shows (the 3-D page, the figure, the study table)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
CELL_TIMEOUT = 300  # [s]


def test_there_are_notebooks():
    assert 3 <= len(BOOKS) <= 4


@pytest.mark.parametrize("path", BOOKS, ids=lambda p: p.stem)
def test_committed_notebooks_have_no_outputs(path):
    nb = json.loads(path.read_text())
    for i, cell in enumerate(nb["cells"]):
        if cell["cell_type"] == "code":
            assert cell.get("outputs") == [], f"{path.name} cell {i} has outputs"
            assert cell.get("execution_count") is None, f"{path.name} cell {i} has a count"
        assert "attachments" not in cell or not cell["attachments"]
    assert "widgets" not in nb.get("metadata", {})


def _execute(path: Path, tmp_path: Path):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()  # raises CellExecutionError with the cell's traceback
    return nb


def _outputs(nb, kind: str) -> list:
    return [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
            if kind in o.get("data", {}) or (kind == "stream" and o.output_type == "stream")]


def _text(nb) -> str:
    return "".join(o.get("text", "") for o in _outputs(nb, "stream"))


@pytest.fixture(autouse=True)
def _inline_matplotlib(monkeypatch):
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")


def test_quick_start(tmp_path):
    nb = _execute(ROOT / "notebooks" / "01_quick_start.ipynb", tmp_path)
    text = _text(nb)
    assert "basis: feasible f̂_I = 0.5090" in text  # the paper's value
    assert "optimal" in text and "omnidirectional-unreachable" in text
    assert any("'angle'" in o["data"]["text/plain"] for o in _outputs(nb, "text/plain"))


def test_spatial_hand_3d(tmp_path):
    nb = _execute(ROOT / "notebooks" / "02_spatial_hand_3d.ipynb", tmp_path)
    frames = [o["data"]["text/html"] for o in _outputs(nb, "text/html")
              if "<iframe srcdoc=" in o["data"]["text/html"]]
    assert len(frames) == 1 and len(frames[0]) > 1_000_000  # the whole page, inline
    values = [float(line.rsplit(": ", 1)[1].split()[0]) for line in _text(nb).splitlines()
              if line.startswith("smallest μ f_n")]
    assert len(values) == 3 and min(values) >= -1e-9 and max(values) < 1e-3  # cones touched


def test_capability_vs_ellipsoid(tmp_path):
    nb = _execute(ROOT / "notebooks" / "03_capability_vs_ellipsoid.ipynb", tmp_path)
    assert len(_outputs(nb, "image/png")) == 1
    assert "the basis search's ellipsoid lies inside the set: True" in _text(nb)


def test_study_on_dask(tmp_path):
    pytest.importorskip("dask.distributed")
    nb = _execute(ROOT / "notebooks" / "04_study_on_dask.ipynb", tmp_path)
    assert re.search(r"\{'chunks': [1-9]\d*, 'complete': True\}", _text(nb))
    tables = [o["data"]["text/html"] for o in _outputs(nb, "text/html")
              if "<table" in o["data"]["text/html"]]
    assert tables and "basis" in tables[-1] and "full" in tables[-1]

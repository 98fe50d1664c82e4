"""The notebooks: committed without outputs, and each one runs top to bottom in fast mode.

Each notebook is executed with nbclient on a fresh ``python3`` kernel (the venv's own
interpreter), from ``notebooks/`` as the working directory, with ``RALTPER_FAST=1``. The
figures go to a temporary folder (``RALTPER_FIGURES_DIR``) and the evaluation output to
another (``RALTPER_RUNS_DIR``), so that running the tests leaves ``docs/figures/`` as
committed. Measured fast-mode time of all four on a loaded 2-core machine: about 2 minutes.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
Image = pytest.importorskip("PIL.Image")

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK_DIR = ROOT / "notebooks"

#: notebook -> the PNGs it must write
FIGURES = {
    "01_risk_regions.ipynb": (
        "fig3_risk_regions.png",
        "fig4_prediction.png",
        "bounds_ellipse_vs_halfspace.png",
    ),
    "02_open_area.ipynb": ("fig6_7_open_area.png",),
    "03_single_lane.ipynb": ("fig8_single_lane.png", "fig9_distance.png"),
    "04_rl_vs_mpc.ipynb": ("rl_vs_mpc.png", "alpha_sweep.png"),
    "05_risk_under_stress.ipynb": ("reliability.png", "stress_suite.png"),
}
CELL_TIMEOUT_S = 600
MIN_PIXEL_STD = 10.0  # grey levels (0-255): a blank or single-colour image is far below


def test_every_notebook_is_listed() -> None:
    assert sorted(p.name for p in NOTEBOOK_DIR.glob("*.ipynb")) == sorted(FIGURES)


@pytest.mark.parametrize("name", sorted(p.name for p in NOTEBOOK_DIR.glob("*.ipynb")))
def test_notebook_is_committed_without_outputs(name: str) -> None:
    nb = nbformat.read(NOTEBOOK_DIR / name, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code, f"{name} has no code cells"
    for i, cell in enumerate(code):
        assert cell.get("outputs", []) == [], f"{name}: code cell {i} has outputs; clear them"
        assert cell.get("execution_count") is None, f"{name}: code cell {i} has an execution count"
    assert nb.metadata.get("kernelspec", {}).get("name") == "python3"


@pytest.mark.parametrize("name", sorted(FIGURES))
def test_notebook_runs_in_fast_mode(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    fig_dir = tmp_path / "figures"
    monkeypatch.setenv("RALTPER_FAST", "1")
    monkeypatch.setenv("RALTPER_FIGURES_DIR", str(fig_dir))
    monkeypatch.setenv("RALTPER_RUNS_DIR", str(tmp_path / "runs"))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("OMP_NUM_THREADS", os.environ.get("OMP_NUM_THREADS", "1"))
    nb = nbformat.read(NOTEBOOK_DIR / name, as_version=4)
    client = nbclient.NotebookClient(
        nb,
        timeout=CELL_TIMEOUT_S,
        kernel_name="python3",
        resources={"metadata": {"path": str(NOTEBOOK_DIR)}},
    )
    started = time.time()
    client.execute()  # raises CellExecutionError on the first failing cell

    errors = [
        o
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.get("outputs", [])
        if o.get("output_type") == "error"
    ]
    assert not errors, errors
    for png in FIGURES[name]:
        path = fig_dir / png
        assert path.is_file(), f"{name} did not write {png}"
        assert path.stat().st_mtime >= started - 1.0, f"{png} is stale"
        with Image.open(path) as img:
            width, height = img.size
            grey = np.asarray(img.convert("L"), dtype=float)
        assert width >= 400 and height >= 300, f"{png} is only {width}x{height}"
        assert grey.std() > MIN_PIXEL_STD, f"{png} looks blank (pixel std {grey.std():.1f})"

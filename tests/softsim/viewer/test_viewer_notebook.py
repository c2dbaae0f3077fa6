"""The example notebook ``docs/notebooks/viewer.ipynb`` runs top to bottom (nbclient) and its
viewer cells display inline: an ``<iframe srcdoc>`` holding the viewer's page."""
from pathlib import Path

import pytest

NOTEBOOK = Path(__file__).resolve().parents[3] / "docs" / "notebooks" / "viewer.ipynb"


def test_the_viewer_notebook_runs_and_displays_the_viewer_inline(tmp_path):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    nbclient.NotebookClient(notebook, timeout=240, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    html = [o["data"]["text/html"] for c in notebook.cells if c.cell_type == "code"
            for o in c.get("outputs", []) if "text/html" in o.get("data", {})]
    assert len(html) == 2 and all(h.startswith("<iframe srcdoc=") for h in html)
    assert all("__VISER_EMBED_DATA__" in h for h in html)
    printed = "".join(o.get("text", "") for c in notebook.cells if c.cell_type == "code" for o in c.get("outputs", []))
    tension = float(printed.split("tension after 4 mm: ")[1].split(" N")[0])
    assert tension > 0.0

"""The notebooks (notebooks/*.ipynb) run top to bottom in a real Jupyter
kernel at small sizes (``NB_SMALL=1``), without an error cell, each showing
at least one figure inline; in git their outputs are cleared. Executing them
needs the ``[notebooks]`` extra (skipped without it)."""

import base64
import json
import os

import pytest

from tests._scripts import ROOT

NOTEBOOKS = sorted(f for f in os.listdir(os.path.join(ROOT, "notebooks")) if f.endswith(".ipynb"))


def test_there_are_four_studies_with_their_outputs_cleared():
    assert len(NOTEBOOKS) >= 4, NOTEBOOKS
    assert not [f for f in os.listdir(os.path.join(ROOT, "notebooks")) if f.endswith(".py")]  # .ipynb is the source
    for name in NOTEBOOKS:
        nb = json.load(open(os.path.join(ROOT, "notebooks", name)))
        code = [c for c in nb["cells"] if c["cell_type"] == "code"]
        assert code and all(not c["outputs"] and c["execution_count"] is None for c in code), name
        assert nb["metadata"]["kernelspec"]["name"] == "python3", name


@pytest.mark.slow
@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs_in_a_kernel(name, tmp_path, monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    monkeypatch.setenv("NB_SMALL", "1")
    monkeypatch.setenv("NB_OUT", str(tmp_path / "out"))  # the notebook creates it
    nb = nbformat.read(os.path.join(ROOT, "notebooks", name), as_version=4)
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": os.path.join(ROOT, "notebooks")}})
    client.execute()  # raises CellExecutionError on an error cell
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    images = [o["data"]["image/png"] for o in outputs if o.output_type == "display_data" and "image/png" in o["data"]]
    assert images, f"{name} shows no figure inline"
    assert all(base64.b64decode(i)[:4] == b"\x89PNG" for i in images)

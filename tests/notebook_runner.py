"""Execute a notebook the way a student's Jupyter would, for the tests."""
import os

import nbformat
from nbclient import NotebookClient


def execute(path, allow_errors=False, timeout=600):
    """Run every cell of a notebook in a fresh kernel, in the notebook's folder.

    Parameters
    ----------
    path : pathlib.Path
    allow_errors : bool
        Keep going past failing cells (their errors stay in the outputs).
    timeout : int
        Seconds one cell may take.

    Returns
    -------
    nbformat.NotebookNode
        The notebook with its outputs.
    """
    nb = nbformat.read(path, as_version=4)
    os.environ.setdefault("MPLBACKEND", "Agg")
    NotebookClient(nb, timeout=timeout, kernel_name="python3", allow_errors=allow_errors,
                   resources={"metadata": {"path": str(path.parent)}}).execute()
    return nb


def errors(nb):
    """The error outputs of an executed notebook, as (cell index, ename, evalue)."""
    return [(i, out.ename, out.evalue)
            for i, cell in enumerate(nb.cells) if cell.cell_type == "code"
            for out in cell.get("outputs", []) if out.output_type == "error"]

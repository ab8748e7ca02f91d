"""Grade one Gradescope submission: ``ROOT/submission`` into ``ROOT/results/results.json``."""
import shutil
import tempfile
from pathlib import Path

from ..catalog import NOTEBOOKS
from .batch import grade_all
from .report import write_atomic


def collect(submission, folder):
    """Copy the graded notebooks found anywhere under ``submission`` into ``folder``.

    Students upload files, folders or zips that Gradescope unpacks, so each
    notebook is looked up by its file name; the first one in sorted path order wins.

    Parameters
    ----------
    submission : pathlib.Path
    folder : pathlib.Path
    """
    folder.mkdir(parents=True, exist_ok=True)
    for nb in NOTEBOOKS:
        found = sorted(p for p in submission.rglob(nb.filename) if p.is_file())
        if found:
            shutil.copyfile(found[0], folder / nb.filename)


def run_gradescope(root):
    """Grade ``root/submission`` and write ``root/results/results.json``.

    Parameters
    ----------
    root : str or pathlib.Path
        Gradescope's ``/autograder`` folder (or a stand-in for tests).

    Returns
    -------
    dict
        The results document.
    """
    root = Path(root)
    with tempfile.TemporaryDirectory(prefix="gradescope-") as scratch:
        submissions, out = Path(scratch) / "submissions", Path(scratch) / "out"
        collect(root / "submission", submissions / "student")
        # Gradescope shows results.json, never the feedback page: its pictures would only cost time.
        [(_, document)] = grade_all(submissions, out, jobs=1, pictures=False)
        write_atomic(root / "results" / "results.json", (out / "student" / "results.json").read_text())
    return document

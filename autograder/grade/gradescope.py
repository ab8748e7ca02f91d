"""Grade one Gradescope submission: ``ROOT/submission`` into ``ROOT/results/results.json``."""
import os
import stat
import tempfile
from pathlib import Path

from ..catalog import NOTEBOOKS
from ..notebooks.read import MAX_BYTES, NotebookError, open_regular
from .batch import grade_all
from .report import write_atomic


def _entries(submission):
    """Every path under ``submission`` that is not a folder (links to folders are listed, not entered)."""
    for top, folders, files in os.walk(submission):  # os.walk does not follow links
        yield from (path for path in (Path(top) / name for name in folders + files)
                    if not stat.S_ISDIR(os.lstat(path).st_mode))


def collect(submission, folder):
    """Copy the graded notebooks found anywhere under ``submission`` into ``folder``.

    Students upload files, folders or zips that Gradescope unpacks, so each
    notebook is looked up by its file name: the first regular file in sorted path
    order wins. Uploads are read as a batch reads a student's folder
    (``open_regular``: no links, pipes or devices); where the only entries of that
    name are links, the first link itself is copied, so that grading refuses it and
    says why; a file over the size limit is copied cut one byte past it, so that
    grading refuses it as too large.

    Parameters
    ----------
    submission : pathlib.Path
    folder : pathlib.Path
    """
    folder.mkdir(parents=True, exist_ok=True)
    entries = sorted(_entries(submission))
    for nb in NOTEBOOKS:
        named = [path for path in entries if path.name == nb.filename]
        for path in named:
            try:
                with open_regular(path) as handle:
                    (folder / nb.filename).write_bytes(handle.read(MAX_BYTES + 1))
                break
            except NotebookError:
                continue
        else:
            links = [path for path in named if path.is_symlink()]
            if links:
                os.symlink(os.readlink(links[0]), folder / nb.filename)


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

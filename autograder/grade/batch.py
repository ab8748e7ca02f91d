"""Grade a folder of submissions in parallel, resuming where an interrupted run stopped."""
import concurrent.futures
import hashlib
import json
import multiprocessing
import os
import sys
import time
import traceback
from pathlib import Path

from ..catalog import NOTEBOOKS
from ..sandbox.session import shared_zygote
from .expected import ensure_expected
from .version import grader_version
from .report import grades_csv, results_json, write_atomic, write_results


def fingerprint(folder):
    """Digest of a submission's graded notebooks and of the grader's version.

    Parameters
    ----------
    folder : pathlib.Path

    Returns
    -------
    str
    """
    digest = hashlib.sha256(grader_version().encode())
    for nb in NOTEBOOKS:
        path = folder / nb.filename
        digest.update(nb.filename.encode())
        try:
            digest.update(path.read_bytes() if path.is_file() else b"<missing>")
        except OSError:
            digest.update(b"<unreadable>")
    return digest.hexdigest()


def student_folders(submissions):
    """The student folders of a submissions folder, sorted by name (hidden ones skipped)."""
    return sorted((p for p in Path(submissions).iterdir() if p.is_dir() and not p.name.startswith(".")),
                  key=lambda p: p.name)


def _previous(path):
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def grade_one(folder, out_dir, pictures=True):
    """Grade one student and write their results.json; returns (student, document).

    ``pictures``: draw the feedback page's pictures.
    A failure of the grader itself is recorded in the document (score 0, no
    fingerprint, so the next run tries again) rather than stopping the batch.
    """
    shared_zygote()  # it loads the numerical libraries while the grader imports its own
    from .feedback import student_page  # matplotlib and the tests: imported only where students are graded
    from .runner import grade_submission
    folder, out_dir = Path(folder), Path(out_dir)
    started = time.monotonic()
    try:
        notebooks = grade_submission(folder, pictures)
        document = results_json(notebooks, fingerprint(folder), time.monotonic() - started)
        page = student_page(folder.name, notebooks)
    except Exception:
        document = _internal_error(traceback.format_exc())
        page = None
    if page is not None:  # the page first: results.json marks the student as done
        write_atomic(out_dir / folder.name / "feedback.html", page)
    write_results(out_dir / folder.name / "results.json", document)
    return folder.name, document


def _internal_error(trace):
    sys.stderr.write(trace)
    return {"score": 0.0, "execution_time": 0.0, "visibility": "visible", "tests": [],
            "output": "The grader failed on this submission; ask the instructor to grade it again.",
            "extra_data": {"fingerprint": None, "internal_error": trace.splitlines()[-1],
                           "notebooks": {nb.stem: {"score": 0.0, "max_score": 0.0, "submitted": False}
                                         for nb in NOTEBOOKS}}}


class Progress:
    """A one-line progress bar on a terminal, one line per student elsewhere."""

    def __init__(self, total, stream=sys.stderr):
        self.total, self.done, self.stream = total, 0, stream
        self.tty = stream.isatty()
        self.started = time.monotonic()

    def step(self, student, document, skipped=False):
        self.done += 1
        width = 30
        filled = width * self.done // max(self.total, 1)
        score = f"{document['score']:.2f}"
        note = " (unchanged, kept)" if skipped else ""
        line = (f"[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} "
                f"{student}: {score}{note}  {time.monotonic() - self.started:.0f}s")
        self.stream.write(("\r" + line.ljust(100)) if self.tty else line + "\n")
        if self.tty and self.done == self.total:
            self.stream.write("\n")
        self.stream.flush()


def _graded(folders, out_dir, jobs, pictures):
    """(student, document) for each folder as it is graded: in this process when one job
    (one grader's memory, not two), else in a pool of ``jobs`` processes."""
    if jobs == 1:
        yield from (grade_one(folder, out_dir, pictures) for folder in folders)
        return
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(max_workers=min(jobs, len(folders)),
                                                mp_context=context) as pool:
        futures = [pool.submit(grade_one, folder, out_dir, pictures) for folder in folders]
        yield from (future.result() for future in concurrent.futures.as_completed(futures))


def grade_all(submissions, out_dir, jobs=None, regrade=False, pictures=True):
    """Grade every student folder of ``submissions`` into ``out_dir``.

    Parameters
    ----------
    submissions : str or pathlib.Path
        ``SUBMISSIONS/<student>/<notebook>.ipynb``.
    out_dir : str or pathlib.Path
    jobs : int, optional
        Students graded at once (default: the machine's cores).
    regrade : bool
        Grade again the students whose results are already there and current.
    pictures : bool
        Draw the feedback pages' pictures.

    Returns
    -------
    list of (str, dict)
        Student and results document, sorted by student.
    """
    out_dir = Path(out_dir)
    folders = student_folders(submissions)
    ensure_expected()
    jobs = min(max(1, jobs or os.cpu_count() or 1), max(len(folders), 1))
    progress = Progress(len(folders))
    rows, todo = [], []
    for folder in folders:
        previous = None if regrade else _previous(out_dir / folder.name / "results.json")
        if previous and previous.get("extra_data", {}).get("fingerprint") == fingerprint(folder):
            rows.append((folder.name, previous))
            progress.step(folder.name, previous, skipped=True)
        else:
            todo.append(folder)
    for student, document in _graded(todo, out_dir, jobs, pictures):
        rows.append((student, document))
        progress.step(student, document)
    rows.sort(key=lambda row: row[0])
    from .feedback import class_page
    write_atomic(out_dir / "index.html", class_page(rows))
    write_atomic(out_dir / "grades.csv", grades_csv(rows))
    return rows

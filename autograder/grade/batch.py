"""Grade a folder of submissions in parallel, resuming where an interrupted run stopped."""
import concurrent.futures
import hashlib
import json
import multiprocessing
import os
import sys
import time
import traceback
import unicodedata
from dataclasses import dataclass
from pathlib import Path

from ..catalog import NOTEBOOKS
from ..notebooks.read import NotebookError, read_regular
from ..sandbox.session import MEMORY_MB, confinement, shared_zygote
from .expected import ensure_expected
from .version import grader_version
from .report import grades_csv, printable, results_json, write_atomic, write_results

#: What the grader writes beside the students' folders in OUT (its temporary files start with a dot).
OWN_FILES = ("grades.csv", "index.html", "written")
#: Output folders of students whose folder name cannot be used as is: this prefix and a digest.
RENAMED = "renamed-"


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
        try:  # read as grading reads it: never through a link, never a pipe or a device
            digest.update(read_regular(path))
        except NotebookError as exc:
            digest.update(f"<refused: {exc}>".encode())
    return digest.hexdigest()


@dataclass(frozen=True)
class Student:
    """One student folder of a batch.

    Parameters
    ----------
    path : pathlib.Path
        The folder in SUBMISSIONS.
    name : str
        Its name as shown in grades.csv, the pages and the terminal (``report.printable``).
    output : str
        The folder under OUT that holds their results: the folder's own name when it is safe,
        else ``RENAMED`` and a digest of the name.
    why : str
        Why the name could not be used as is ("" when it was).
    """

    path: Path
    name: str
    output: str
    why: str = ""

    @property
    def notes(self):
        """What the student is told about their folder's name."""
        return [f"The name of your folder, {self.name}, cannot name an output folder ({self.why}); "
                f"your results are in {self.output}/ instead."] if self.why else []


def _same_file_name(name):
    """Names equal under this key are one file on a case- or normalisation-insensitive disk."""
    return unicodedata.normalize("NFC", name).casefold()


def _unsafe(name, taken):
    key = _same_file_name(name)
    if printable(name) != name:
        return "it holds control characters, a backslash or bytes that are not UTF-8 text"
    if key in {_same_file_name(own) for own in OWN_FILES}:
        return "the grader writes a file of that name beside the students' folders"
    if key.startswith(RENAMED):
        return f"names starting with {RENAMED} are kept for renamed folders"
    if key in taken:
        return "it differs only in letter case or accents' encoding from another student's folder"
    return ""


def student_folders(submissions):
    """The student folders of a submissions folder, sorted by name (hidden ones skipped).

    A folder that is a symbolic link is listed (it gets a row, every notebook refused).

    Parameters
    ----------
    submissions : str or pathlib.Path

    Returns
    -------
    list of Student
    """
    paths = sorted((p for p in Path(submissions).iterdir() if p.is_dir() and not p.name.startswith(".")),
                   key=lambda p: printable(p.name))
    students, taken = [], set()
    for path in paths:
        why = _unsafe(path.name, taken)
        taken.add(_same_file_name(path.name))
        output = RENAMED + hashlib.sha256(os.fsencode(path.name)).hexdigest()[:16] if why else path.name
        students.append(Student(path, printable(path.name), output, why))
    return students


def _previous(path):
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def grade_one(student, out_dir, pictures=True, memory_mb=MEMORY_MB):
    """Grade one student and write their feedback.html and results.json; returns (name, document).

    A failure of the grader itself is recorded in the document and the page (score 0, no
    fingerprint, so the next run tries again; the student is told it is not their fault)
    rather than stopping the batch.

    Parameters
    ----------
    student : Student
    out_dir : pathlib.Path
    pictures : bool
        Draw the feedback page's pictures.
    memory_mb : float
        Memory each sandbox worker may hold.

    Returns
    -------
    tuple (str, dict)
    """
    shared_zygote()  # it loads the numerical libraries while the grader imports its own
    from .feedback import student_page  # matplotlib and the tests: imported only where students are graded
    from .runner import grade_submission
    out_dir = Path(out_dir) / student.output
    started = time.monotonic()
    try:
        notebooks = grade_submission(student.path, pictures, memory_mb)
        document = results_json(notebooks, fingerprint(student.path), time.monotonic() - started,
                                student.notes)
        page = student_page(student.name, notebooks, student.notes)
    except Exception:
        document = _internal_error(traceback.format_exc(), student.notes)
        page = student_page(student.name, [], [document["output"]])
    document["extra_data"]["confinement"] = confinement()[0]  # the protection this grading had
    write_atomic(out_dir / "feedback.html", page)  # the page first: results.json marks the student as done
    write_results(out_dir / "results.json", document)
    return student.name, document


def _internal_error(trace, notes):
    sys.stderr.write("\n".join(map(printable, trace.split("\n"))))
    last = printable(trace.strip().splitlines()[-1])
    told = ("The grader itself failed on this submission: this is not your fault and says nothing "
            "about your work. The score of 0 only holds its place; the next grading run grades this "
            f"submission again. (Internal error: {last})")
    return {"score": 0.0, "execution_time": 0.0, "visibility": "visible", "tests": [],
            "output": "\n".join([*notes, told]),
            "extra_data": {"fingerprint": None, "internal_error": last,
                           "notebooks": {nb.stem: {"score": 0.0, "max_score": 0.0, "submitted": False}
                                         for nb in NOTEBOOKS}}}


class Progress:
    """A one-line progress bar on a terminal, one line per student elsewhere.

    Student names come already ``printable``: no escape code reaches the terminal.
    """

    def __init__(self, total, stream=sys.stderr):
        self.total, self.done, self.stream = total, 0, stream
        self.tty = stream.isatty()
        self.started = time.monotonic()

    def step(self, student, document, skipped=False):
        self.done += 1
        width = 30
        filled = width * self.done // max(self.total, 1)
        score = f"{document['score']:.2f}"
        note = " (unchanged, kept)" if skipped else \
            " (the grader failed: graded again next run)" if "internal_error" in document["extra_data"] else ""
        line = (f"[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} "
                f"{student}: {score}{note}  {time.monotonic() - self.started:.0f}s")
        self.stream.write(("\r" + line.ljust(100)) if self.tty else line + "\n")
        if self.tty and self.done == self.total:
            self.stream.write("\n")
        self.stream.flush()


def _graded(students, out_dir, jobs, pictures):
    """(student, document) for each folder as it is graded: in this process when one job
    (one grader's memory, not two), else in a pool of ``jobs`` processes."""
    if jobs == 1:
        yield from (grade_one(student, out_dir, pictures) for student in students)
        return
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(max_workers=min(jobs, len(students)),
                                                mp_context=context) as pool:
        futures = [pool.submit(grade_one, student, out_dir, pictures) for student in students]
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
    students = student_folders(submissions)
    ensure_expected()
    jobs = min(max(1, jobs or os.cpu_count() or 1), max(len(students), 1))
    progress = Progress(len(students))
    rows, todo = [], []
    for student in students:
        previous = None if regrade else _previous(out_dir / student.output / "results.json")
        if previous and previous.get("extra_data", {}).get("fingerprint") == fingerprint(student.path):
            rows.append((student.name, previous))
            progress.step(student.name, previous, skipped=True)
        else:
            todo.append(student)
    for name, document in _graded(todo, out_dir, jobs, pictures):
        rows.append((name, document))
        progress.step(name, document)
    rows.sort(key=lambda row: row[0])
    from .feedback import class_page
    from .written import write_written_pages
    write_written_pages([(s.name, s.path, out_dir / s.output) for s in students], out_dir)
    write_atomic(out_dir / "index.html", class_page(rows, {s.name: s.output for s in students}))
    write_atomic(out_dir / "grades.csv", grades_csv(rows))
    return rows

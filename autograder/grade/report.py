"""Write grading results: ``OUT/<student>/results.json`` (Gradescope's schema) and ``OUT/grades.csv``.

Every file is written to a temporary name beside its target and renamed into
place, so a reader (or a batch killed halfway) never sees half a file.
"""
import csv
import io
import json
import os
import tempfile
import unicodedata
from pathlib import Path

from ..catalog import NOTEBOOKS


# Characters that must not reach a terminal, a CSV row or a page raw: controls (escape codes,
# carriage returns, newlines), invisible format characters (bidirectional overrides), line and
# paragraph separators, and lone surrogates (bytes of a file name that are not UTF-8).
_HIDDEN = {"Cc", "Cf", "Cs", "Zl", "Zp"}
# What a spreadsheet may run as a formula when a cell starts with it (OWASP's CSV injection rule).
_FORMULA = ("=", "+", "-", "@", "\t", "\r")


def printable(text):
    """``text`` with every character that could act on a terminal or a table written as an escape.

    Undecodable bytes of a file name (``os.fsdecode``'s surrogates) come out as ``\\x80`` to
    ``\\xff``, ASCII controls as ``\\x00`` to ``\\x7f``, other hidden characters as ``\\uNNNN``
    or ``\\UNNNNNNNN``, and a backslash as two, so that different texts stay different.

    Parameters
    ----------
    text : str

    Returns
    -------
    str
    """
    def one(ch):
        code = ord(ch)
        if ch == "\\":
            return "\\\\"
        if 0xDC80 <= code <= 0xDCFF:
            return f"\\x{code - 0xDC00:02x}"
        if unicodedata.category(ch) not in _HIDDEN:
            return ch
        return f"\\x{code:02x}" if code < 0x80 else f"\\u{code:04x}" if code < 0x10000 else f"\\U{code:08x}"
    return "".join(map(one, text))


def _text_cell(text):
    """A CSV cell a spreadsheet shows as text, never runs as a formula."""
    return "'" + text if text.startswith(_FORMULA) else text


def write_atomic(path, text):
    """Replace ``path`` with ``text`` in one step; mode 0644, as ``open`` makes it under the usual
    umask (mkstemp's 0600 kept an unprivileged grader from reading the expected values root made).

    Parameters
    ----------
    path : pathlib.Path
    text : str
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o644)
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def results_json(notebooks, fingerprint, seconds, notes=()):
    """Gradescope's results document for one student.

    Parameters
    ----------
    notebooks : list of autograder.testing.run.NotebookResult
    fingerprint : str
        Digest of the submission's graded files (used to resume a batch).
    seconds : float
        Grading time.
    notes : sequence of str
        Notes on the whole submission, before the notebooks' own.

    Returns
    -------
    dict
    """
    tests = [{"name": t.name, "score": t.score, "max_score": t.max_score,
              "status": "passed" if t.passed else "failed", "output": t.output,
              "visibility": "visible"}
             for nb in notebooks for t in nb.tests]
    notes = [*notes, *(f"{nb.stem}: {note}" for nb in notebooks for note in nb.notes)]
    return {
        "score": round(sum(nb.score for nb in notebooks), 4),
        "execution_time": round(seconds, 1),
        "output": "\n".join(notes) if notes else "All notebooks were read.",
        "visibility": "visible",
        "stdout_visibility": "hidden",
        "tests": tests,
        "extra_data": {"fingerprint": fingerprint,
                       "notebooks": {nb.stem: {"score": nb.score, "max_score": nb.max_score,
                                               "submitted": nb.submitted} for nb in notebooks}},
    }


def grades_csv(rows):
    """The class's grades.csv text.

    Parameters
    ----------
    rows : list of (str, dict)
        Student name (already ``printable``: no raw control character can break a row)
        and their results document, in any order.

    Returns
    -------
    str
        Header ``student,<stems...>,total,max_total``; one row per student, sorted. A name
        that starts like a formula is written after a single quote.
    """
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["student", *(nb.stem for nb in NOTEBOOKS), "total", "max_total"])
    for student, document in sorted(rows, key=lambda row: row[0]):
        per = document["extra_data"]["notebooks"]
        writer.writerow([_text_cell(student), *(_number(per[nb.stem]["score"]) for nb in NOTEBOOKS),
                         _number(document["score"]),
                         _number(sum(per[nb.stem]["max_score"] for nb in NOTEBOOKS))])
    return out.getvalue()


def _number(x):
    return f"{x:.2f}"


def write_results(path, document):
    """Write one results.json atomically."""
    write_atomic(path, json.dumps(document, indent=1, sort_keys=False) + "\n")

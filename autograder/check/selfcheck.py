"""``python -m autograder check NOTEBOOK`` and ``check()`` in a notebook: run a notebook's public
checks and print a report.

The student's functions run in plain child processes (:mod:`.local`), so the
self-check works wherever the packages install: Linux, macOS, Windows.
"""
import json
from collections import OrderedDict
from pathlib import Path

from ..catalog import BY_FILENAME, NOTEBOOKS
from .local import LocalRunner
from ..testing.run import run_tests
from .public import public_checks

#: The points of each graded function, written here by the student release (which has no hidden tests).
POINTS_FILE = Path(__file__).resolve().parent / "points.json"

REMINDER = ("These are public checks only: shapes, types and properties you can verify yourself.\n"
            "Your grade comes from hidden tests at other inputs, so passing here is necessary, not sufficient.")


def self_check(path):
    """Run the public checks of the notebook at ``path``.

    Parameters
    ----------
    path : str or pathlib.Path
        A student's notebook, named as in the course (e.g. ``zermelos_problem.ipynb``).

    Returns
    -------
    autograder.testing.run.NotebookResult

    Raises
    ------
    KeyError
        When the file name is not one of the course's graded notebooks.
    """
    path = Path(path)
    return check_code(BY_FILENAME[path.name], path)


def check_code(notebook, code, functions=()):
    """Run the public checks of one notebook on a file or on code cells.

    Parameters
    ----------
    notebook : autograder.catalog.Notebook
    code : pathlib.Path or list of autograder.notebooks.read.CodeCell
        The notebook file, or the cells a notebook's kernel ran.
    functions : sequence of str
        Check only these graded functions (default: all).

    Returns
    -------
    autograder.testing.run.NotebookResult
    """
    tests = [t for t in public_checks(notebook) if not functions or t.function in functions]
    with LocalRunner() as runner:
        return run_tests(notebook, code, tests, runner)


def notebook_of(functions, defined=()):
    """The graded notebook that the named functions belong to or, with none named, the one whose
    graded functions are most among ``defined``.

    Raises
    ------
    ValueError
        When the names are not graded functions of one notebook.
    """
    if functions:
        owners = {nb for nb in NOTEBOOKS for f in functions if f in nb.graded}
        unknown = [f for f in functions if not any(f in nb.graded for nb in NOTEBOOKS)]
        if unknown or len(owners) != 1:
            raise ValueError(f"check takes graded functions of one notebook; not: {', '.join(unknown) or functions}")
        return owners.pop()
    best = max(NOTEBOOKS, key=lambda nb: len(set(nb.graded) & set(defined)))
    if not set(best.graded) & set(defined):
        raise ValueError("none of the graded functions is defined yet: run the cells of your functions first")
    return best


def report(result):
    """The self-check's text: one block per function, then the reminder.

    Parameters
    ----------
    result : autograder.testing.run.NotebookResult

    Returns
    -------
    str
    """
    lines = [f"Self-check of {result.stem}"]
    lines += [f"  note: {note}" for note in result.notes]
    by_function = OrderedDict()
    for test in result.tests:
        by_function.setdefault(test.function, []).append(test)
    worth = grading_points().get(result.stem, {})
    for function, tests in by_function.items():
        passed = sum(t.passed for t in tests)
        points = f" (worth {worth[function]:g} points in grading)" if function in worth else ""
        lines.append(f"\n{function}{points}: {passed}/{len(tests)} checks pass")
        for test in tests:
            what, verdict = test.output.split("\n", 1)
            lines.append(f"  [{'ok' if test.passed else 'FAIL'}] {what}")
            if verdict != "Passed.":  # a failure's reason, or a pass's note
                lines.append(f"         {verdict}")
    lines += ["", REMINDER]
    return "\n".join(lines)


def grading_points():
    """{notebook stem: {function: points}} of the hidden tests, as the student release writes them
    in ``POINTS_FILE`` (empty where there is none: the self-check never reads the hidden tests)."""
    try:
        return json.loads(POINTS_FILE.read_text())
    except (OSError, ValueError):
        return {}

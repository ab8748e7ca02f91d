"""``python -m autograder check NOTEBOOK``: run a notebook's public checks and print a report."""
from collections import OrderedDict
from pathlib import Path

from ..catalog import BY_FILENAME
from ..sandbox.session import Sandbox
from ..testing.run import run_tests
from .public import public_checks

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
    notebook = BY_FILENAME[path.name]
    with Sandbox() as sandbox:
        return run_tests(notebook, path, public_checks(notebook.stem), sandbox)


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
    for function, tests in by_function.items():
        passed = sum(t.passed for t in tests)
        lines.append(f"\n{function}: {passed}/{len(tests)} checks pass")
        for test in tests:
            what, verdict = test.output.split("\n", 1)
            lines.append(f"  [{'ok' if test.passed else 'FAIL'}] {what}")
            if verdict != "Passed.":  # a failure's reason, or a pass's note
                lines.append(f"         {verdict}")
    lines += ["", REMINDER]
    return "\n".join(lines)

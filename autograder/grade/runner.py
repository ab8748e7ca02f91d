"""Grade one submission: every notebook's hidden tests, with the reference filling in."""
import importlib

from ..catalog import NOTEBOOKS
from ..sandbox.session import MEMORY_MB, Sandbox
from ..testing.run import run_tests
from .expected import load_expected, seed_path
from .hidden import hidden_figures, hidden_tests
from .references import dependencies, given_chunks, reference_chunks, secret_lines


class Reference:
    """The reference code of one notebook, as the hidden tests need it.

    Parameters
    ----------
    notebook : autograder.catalog.Notebook
    """

    def __init__(self, notebook):
        self.notebook = notebook
        self._expected, self._seconds = load_expected(notebook)

    @property
    def module(self):
        """The reference module (imported only when a check needs more than the expected values)."""
        return importlib.import_module(self.notebook.reference)

    def expected(self, test):
        """The reference's values of a test's calls, computed beforehand (by call index)."""
        return self._expected.get(test.key, {})

    def seconds(self, test):
        """CPU seconds the reference took for a test's calls (None when not measured)."""
        return self._seconds.get(test.key)

    def dependencies(self, function):
        return dependencies(self.notebook, function)

    def chunks(self, names):
        return reference_chunks(self.notebook, names)

    def given(self, drivers):
        return given_chunks(self.notebook, drivers)

    def scrub(self, text):
        """``text`` with every line that quotes the reference's non-public source withheld."""
        secret = secret_lines(self.notebook)
        return "\n".join("(withheld: this line quotes the reference solution)"
                         if any(s in line for s in secret) else line for line in text.split("\n"))


def grade_notebook(notebook, path, sandbox, pictures=True):
    """Run one notebook's hidden tests against the file a student handed in.

    Parameters
    ----------
    notebook : autograder.catalog.Notebook
    path : pathlib.Path
    sandbox : autograder.sandbox.session.Sandbox
    pictures : bool
        Draw the feedback page's pictures.

    Returns
    -------
    autograder.testing.run.NotebookResult
    """
    return run_tests(notebook, path, hidden_tests(notebook.stem), sandbox, Reference(notebook),
                     hidden_figures(notebook.stem) if pictures else ())


def grade_submission(folder, pictures=True, memory_mb=MEMORY_MB):
    """Grade every notebook of one student's folder.

    Parameters
    ----------
    folder : pathlib.Path
    pictures : bool
        Draw the feedback page's pictures.
    memory_mb : float
        Memory each sandbox worker may hold (see :class:`autograder.sandbox.session.Sandbox`).

    Returns
    -------
    list of autograder.testing.run.NotebookResult
        In the catalog's order.
    """
    with Sandbox(seed_cache=seed_path(), memory_mb=memory_mb) as sandbox:
        return [grade_notebook(nb, folder / nb.filename, sandbox, pictures) for nb in NOTEBOOKS]

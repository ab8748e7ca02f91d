"""Grade one submission: every notebook's hidden tests, with the reference filling in."""
from ..catalog import NOTEBOOKS
from ..sandbox.session import MEMORY_MB, Sandbox
from ..testing.reference import MissingExpected, Reference
from ..testing.run import run_tests
from .expected import load_expected, seed_path
from .hidden import hidden_figures, hidden_tests
from .references import dependencies, given_chunks, reference_chunks, secret_lines


class NotebookReference(Reference):
    """The reference of one notebook, as the hidden tests need it: its values from the
    expected-values process, its code from its ``solutions`` module.

    Parameters
    ----------
    notebook : autograder.catalog.Notebook

    Raises
    ------
    MissingExpected
        When this grader version's expected values of the notebook were not made
        (:func:`autograder.grade.expected.ensure_expected` makes them).
    """

    def __init__(self, notebook):
        self.notebook = notebook
        self._expected, self._seconds = load_expected(notebook)

    def expected(self, test):
        try:
            return self._expected[test.key]
        except KeyError:
            raise MissingExpected(f"no expected values for {self.notebook.stem}::{test.key}") from None

    def seconds(self, test):
        return self._seconds.get(test.key)

    def dependencies(self, function):
        return dependencies(self.notebook, function)

    def chunks(self, names):
        return reference_chunks(self.notebook, names)

    def given(self, drivers):
        return given_chunks(self.notebook, drivers)

    def scrub(self, text):
        """Every line that quotes the reference's non-public source withheld."""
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
    return run_tests(notebook, path, hidden_tests(notebook), sandbox, NotebookReference(notebook),
                     hidden_figures(notebook) if pictures else ())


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

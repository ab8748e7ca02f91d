"""Notebooks filled with other code than the reference: mutants and alternative implementations.

They are what the grader's own tests and the example class are made of: a
mutant is the solved notebook with one small, realistic mistake in one graded
function; an alternative fills the stubs with another correct implementation.
"""
from dataclasses import dataclass

from .solved import fill_stubs, reference_source


@dataclass(frozen=True)
class Mutation:
    """One mistake in one graded function: a piece of its reference source replaced.

    Parameters
    ----------
    function : str
        The graded function changed.
    old, new : str
        Text of the reference source and what it becomes (``old`` must occur).
    what : str
        The mistake, in a few words.
    """

    function: str
    old: str
    new: str
    what: str

    def source(self, notebook):
        """The mutated source of the function."""
        original = reference_source(notebook, self.function)
        if self.old not in original:
            raise ValueError(f"{notebook.stem}::{self.function}: {self.old!r} is not in the reference")
        return original.replace(self.old, self.new, 1)


def mutated_notebook(notebook, mutations):
    """The solved notebook with some graded functions mutated (at most one mutation each).

    Parameters
    ----------
    notebook : autograder.catalog.Notebook
    mutations : iterable of Mutation

    Returns
    -------
    nbformat.NotebookNode
    """
    sources = {name: reference_source(notebook, name) for name in notebook.graded}
    changed = set()
    for mutation in mutations:
        if mutation.function in changed:
            raise ValueError(f"two mutations of {mutation.function}")
        changed.add(mutation.function)
        sources[mutation.function] = mutation.source(notebook)
    return fill_stubs(notebook, sources)

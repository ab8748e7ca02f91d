"""Notebooks filled with other code than the reference: mutants and alternative implementations.

They are what the grader's own tests and the example class are made of: a
mutant is the solved notebook with one small, realistic mistake in one graded
function; an alternative fills the stubs with another correct implementation.
"""
from .solved import fill_stubs, reference_source


def mutated_source(notebook, mutation):
    """The source of a graded function with a mutation applied.

    Parameters
    ----------
    notebook : autograder.catalog.Notebook
    mutation : autograder.testing.spec.Mutation

    Returns
    -------
    str

    Raises
    ------
    ValueError
        When the mutation's ``old`` text is not in the reference's source.
    """
    original = reference_source(notebook, mutation.function)
    if mutation.old not in original:
        raise ValueError(f"{notebook.stem}::{mutation.function}: {mutation.old!r} is not in the reference")
    return original.replace(mutation.old, mutation.new, 1)


def mutated_notebook(notebook, mutations):
    """The solved notebook with some graded functions mutated (at most one mutation each).

    Parameters
    ----------
    notebook : autograder.catalog.Notebook
    mutations : iterable of autograder.testing.spec.Mutation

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
        sources[mutation.function] = mutated_source(notebook, mutation)
    return fill_stubs(notebook, sources)


def rounds(mutations):
    """Mutations of one notebook in rounds holding at most one mutation per function.

    Parameters
    ----------
    mutations : iterable of autograder.testing.spec.Mutation

    Returns
    -------
    list of list
        Each a valid ``mutations`` argument of :func:`mutated_notebook`.
    """
    out = []
    for mutation in mutations:
        for group in out:
            if all(m.function != mutation.function for m in group):
                group.append(mutation)
                break
        else:
            out.append([mutation])
    return out

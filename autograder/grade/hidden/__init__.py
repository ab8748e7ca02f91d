"""The hidden tests, one module per notebook, which its catalog entry names (``Notebook.hidden``).

Each defines ``TESTS`` (:class:`autograder.testing.spec.Case`), ``MUTANTS`` (the realistic
mistakes, :class:`autograder.testing.spec.Mutation`, each of which must cost points on its own
function and nowhere else) and, optionally, ``FIGURES`` (the feedback pictures).
"""
import importlib


def hidden_tests(notebook):
    """The hidden tests of one notebook.

    Parameters
    ----------
    notebook : autograder.catalog.Notebook

    Returns
    -------
    tuple of autograder.testing.spec.Case
    """
    return importlib.import_module(notebook.hidden).TESTS


def hidden_figures(notebook):
    """The feedback pictures of one notebook (empty when it has none).

    Parameters
    ----------
    notebook : autograder.catalog.Notebook

    Returns
    -------
    tuple of autograder.testing.spec.Figure
    """
    return getattr(importlib.import_module(notebook.hidden), "FIGURES", ())


def mutants(notebook):
    """The realistic mistakes that one notebook's hidden tests must catch.

    Parameters
    ----------
    notebook : autograder.catalog.Notebook

    Returns
    -------
    tuple of autograder.testing.spec.Mutation
    """
    return importlib.import_module(notebook.hidden).MUTANTS

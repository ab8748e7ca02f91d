"""Public checks, one module per notebook, which its catalog entry names (``Notebook.checks``),
each defining ``CHECKS``.

They verify what a student can verify alone (shapes, types, boundary values,
the costate equation following from the Hamiltonian...) and never import the
reference solutions: the student release ships them.
"""
import importlib


def public_checks(notebook):
    """The self-check of one notebook.

    Parameters
    ----------
    notebook : autograder.catalog.Notebook

    Returns
    -------
    tuple of autograder.testing.spec.Case
    """
    return importlib.import_module(notebook.checks).CHECKS

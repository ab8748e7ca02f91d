"""Public checks, one module per notebook (named after its stem), each defining ``CHECKS``.

They verify what a student can verify alone (shapes, types, boundary values,
the costate equation following from the Hamiltonian...) and never import the
reference solutions: the student release ships them.
"""
import importlib


def public_checks(stem):
    """The tuple of :class:`autograder.testing.spec.Case` of one notebook's self-check."""
    return importlib.import_module(f"{__name__}.{stem}").CHECKS

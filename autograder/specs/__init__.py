"""The hidden tests, one module per notebook (named after its stem), each defining ``TESTS``."""
import importlib


def tests_for(stem):
    """The tuple of :class:`autograder.grade.spec.Test` of one notebook."""
    return importlib.import_module(f"{__name__}.{stem}").TESTS

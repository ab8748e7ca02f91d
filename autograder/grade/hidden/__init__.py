"""The hidden tests, one module per notebook (named after its stem), each defining ``TESTS``."""
import importlib


def hidden_tests(stem):
    """The tuple of :class:`autograder.testing.spec.Test` of one notebook."""
    return importlib.import_module(f"{__name__}.{stem}").TESTS

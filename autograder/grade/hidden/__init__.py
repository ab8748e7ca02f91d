"""The hidden tests, one module per notebook (named after its stem), each defining ``TESTS``."""
import importlib


def hidden_tests(stem):
    """The tuple of :class:`autograder.testing.spec.Case` of one notebook."""
    return importlib.import_module(f"{__name__}.{stem}").TESTS


def hidden_figures(stem):
    """The feedback pictures of one notebook (``FIGURES``, empty when it has none)."""
    return getattr(importlib.import_module(f"{__name__}.{stem}"), "FIGURES", ())

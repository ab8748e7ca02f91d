"""What a run of tests may ask of the reference's side: the :class:`Reference` interface.

The grader's implementation (:class:`autograder.grade.runner.NotebookReference`) reads the
reference's values from the expected-values process (:mod:`autograder.grade.expected`) and its
code from the ``solutions`` module; the student's self-check has no reference at all
(:class:`NoReference`). Nothing here computes a reference value.
"""
from typing import Protocol


class MissingExpected(LookupError):
    """A check asked for a reference value that was not computed beforehand: an error of the
    grader (stale or missing expected values, or a check that needs a value its run cannot have),
    never the student's; it is not caught as a student's bad value is."""


class Reference(Protocol):
    """The reference's side of one notebook's tests."""

    def expected(self, test):
        """The reference's values of a case's calls, computed beforehand.

        Parameters
        ----------
        test : autograder.testing.spec.Case

        Returns
        -------
        dict
            {call index: value}; every index of the case's calls when the run has a reference.

        Raises
        ------
        MissingExpected
            When the run has a reference but no values for this case.
        """

    def seconds(self, test):
        """CPU seconds the reference took for a case's calls.

        Parameters
        ----------
        test : autograder.testing.spec.Case

        Returns
        -------
        float or None
            None when not measured (the sandbox then uses the case's ``timeout``).
        """

    def dependencies(self, function):
        """Graded functions that the reference's ``function`` calls, directly or not.

        Parameters
        ----------
        function : str

        Returns
        -------
        iterable of str
            The reference's versions of these stand in for the student's in an isolated case.
        """

    def chunks(self, names):
        """The reference code of the named graded functions, as sandbox chunks.

        Parameters
        ----------
        names : iterable of str

        Returns
        -------
        list of dict
        """

    def given(self, drivers):
        """The given functions and the named drivers, as sandbox chunks.

        Parameters
        ----------
        drivers : iterable of str

        Returns
        -------
        list of dict
        """

    def scrub(self, text):
        """``text`` as the student may read it (what quotes the reference withheld).

        Parameters
        ----------
        text : str

        Returns
        -------
        str
        """


class NoReference(Reference):
    """A run without a reference (the student's self-check): every case runs the student's own
    chain, and a check asking for a reference value is an error (:class:`MissingExpected`)."""

    def expected(self, test):
        return {}

    def seconds(self, test):
        return None

    def dependencies(self, function):
        return []

    def chunks(self, names):
        return []

    def given(self, drivers):
        return []

    def scrub(self, text):
        return text

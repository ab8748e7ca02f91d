"""The vocabulary of the declarative test specifications: the hidden tests
(``autograder/grade/hidden``), the mistakes they must catch, and the public
self-checks (``autograder/check/public``).

A test names the graded function it is about, the calls to make in the
student's namespace, how many points it is worth, one sentence saying what it
checks, and a check that turns the student's results (beside the reference's)
into a fraction of the points and a message.
"""
from dataclasses import dataclass, field

#: Seconds the grader may spend checking one test's values (integrating a student's shooting
#: result, drawing a picture): past it the test fails, and costs nothing else.
BUDGET = 5.0
#: A call's time limit in the sandbox: this many times the reference's own time for the test's
#: calls (CPU seconds, measured when the expected values are made), plus the allowance below for
#: compiling and warming up, never more than the test's ``timeout``.
LIMIT_FACTOR = 10.0
COMPILE_ALLOWANCE = 10.0
#: The ``function`` of a test of a notebook's whole chain (several of the student's functions
#: together): reported as ``<stem>::whole_chain::<name>``, its points nobody's function's.
WHOLE_CHAIN = "whole_chain"


@dataclass(frozen=True)
class Result:
    """An argument that is the result of an earlier call of the same test.

    Parameters
    ----------
    call : int
        Index of the earlier call.
    item : tuple of int
        Indices into that result (e.g. ``(0,)`` for the first returned item).
    """

    call: int
    item: tuple = ()

    def take(self, value):
        """The argument, out of the value that call ``call`` returned.

        Parameters
        ----------
        value : object
            What the earlier call returned (the student's or the reference's).

        Returns
        -------
        object
        """
        for i in self.item:
            value = value[i]
        return value


@dataclass(frozen=True)
class Call:
    """One call of a function, in the student's namespace and, for comparison, the reference's.

    Parameters
    ----------
    function : str
    args : tuple
        Plain values (numbers, arrays, strings...) or :class:`Result`.
    kwargs : dict
    """

    function: str
    args: tuple = ()
    kwargs: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Score:
    """A check's verdict: the fraction of the points earned and what to tell the student."""

    fraction: float
    message: str = ""


@dataclass(frozen=True)
class Case:
    """One test case: a hidden test or a public self-check.

    Parameters
    ----------
    function : str
        The graded function the test is about (its points go to that function),
        or :data:`WHOLE_CHAIN` for a test of the student's whole chain.
    name : str
        Short name, unique within the function; the full test name is
        ``<notebook stem>::<function>::<name>``.
    what : str
        One sentence for the student: what is checked.
    points : float
    calls : tuple of Call
    check : callable
        ``check(outcome) -> Score`` with an :class:`autograder.testing.outcome.Outcome`.
    isolated : bool
        When true, every other graded function the tested one uses is the
        reference's, so that a mistake elsewhere costs nothing here. When
        false, the student's own chain runs end to end.
    timeout : float
        Seconds each call may take at most; the limit actually set is
        ``limit_factor`` x the reference's time + ``compile_allowance``, when
        that is smaller (and the reference's time is known).
    drivers : tuple of str
        Public functions of the reference module (solver set-ups, not graded
        functions) run in the student's namespace, so that they call the
        student's code: the end-to-end tests call them.
    budget : float
        Seconds the check may compute on the student's values in the grader.
    limit_factor, compile_allowance : float
        How the sandbox's time limit is sized from the reference's time.
    reveals : bool
        Its arguments lie near answers that other tests ask for (a warm start
        near an optimum, the optimal boundary values): it runs after every test
        that does not, since a worker may keep what it was given.
    alone : Case, optional
        What to run instead, with the student's own functions, when a call of
        an isolated test fails inside the reference code standing in for
        them (``jax.jacfwd`` through the reference's odeint): same function,
        name and points, its check needing no reference value. Default: this
        test itself, with the student's own functions.
    """

    function: str
    name: str
    what: str
    points: float
    calls: tuple
    check: object
    isolated: bool = True
    timeout: float = 30.0
    drivers: tuple = ()
    budget: float = BUDGET
    limit_factor: float = LIMIT_FACTOR
    compile_allowance: float = COMPILE_ALLOWANCE
    reveals: bool = False
    alone: object = None

    def time_limit(self, reference_seconds):
        """Seconds each call may take in the sandbox, given the reference's time (None: unknown)."""
        if reference_seconds is None:
            return self.timeout
        return min(self.timeout, round(self.limit_factor * reference_seconds + self.compile_allowance, 1))

    @property
    def key(self):
        """``<function>::<name>``: unique within a notebook."""
        return f"{self.function}::{self.name}"


@dataclass(frozen=True)
class Figure:
    """A picture for the student's feedback page, drawn from what one test's calls returned.

    Parameters
    ----------
    title : str
    test : str
        ``<function>::<test name>`` of the test whose results it draws.
    draw : callable
        ``draw(outcome, axes_factory) -> matplotlib.figure.Figure``; it may raise
        on a student's malformed values, and then there is no picture.
    budget : float
        Seconds drawing may take in the grader; past it there is no picture.
    """

    title: str
    test: str
    draw: object
    budget: float = BUDGET


@dataclass(frozen=True)
class Mutation:
    """A realistic mistake in one graded function: a piece of its reference source replaced
    (:func:`autograder.assign.variants.mutated_notebook` makes the notebook).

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

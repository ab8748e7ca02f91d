"""Ready-made checks for the specifications: each turns an Outcome into a Score."""
from .compare import mismatch
from .spec import Score


def failure(result):
    """Why a call did not give a value (exception, time-out, crash), or None when it did."""
    if result.status == "ok":
        return None
    if result.status == "missing":
        return "the function is not defined"
    if result.status == "error" and result.message.startswith("NotImplementedError"):
        return "not implemented yet (the stub still raises NotImplementedError)"
    return result.message


def per_call(reason, calls=None):
    """A check scoring each call on its own: the fraction of calls without a reason to fail.

    Parameters
    ----------
    reason : callable
        ``reason(outcome, i) -> str or None`` for a call that returned a value.
    calls : sequence of int, optional
        Which calls are scored (default: all); the others only feed later calls.

    Returns
    -------
    callable
        ``check(outcome) -> Score``.
    """
    def check(outcome):
        indices = range(len(outcome.test.calls)) if calls is None else calls
        reasons = []
        root = next((failure(r) for r in outcome.student if r.status not in ("ok", "not run")), None)
        for i in indices:
            result = outcome.student[i]
            why = (root if result.status == "not run" else failure(result)) or reason(outcome, i)
            if why:
                reasons.append(why)
        n = len(indices)
        if not reasons:
            return Score(1.0)
        prefix = "" if n == 1 else f"{len(reasons)} of {n} cases failed; first: "
        return Score((n - len(reasons)) / n, prefix + reasons[0])
    return check


def matches_reference(rtol=1e-6, atol=1e-9, calls=None):
    """Each call's value equals the reference's for the same arguments, within tolerances."""
    return per_call(lambda outcome, i: mismatch(outcome.student[i].value, outcome.reference(i),
                                                rtol, atol), calls)


class Recorder:
    """A stand-in for a student's vectorised function that records the inputs it is called with.

    Run a property helper that takes a callable (an Euler-Lagrange residual, a
    cost by quadrature) once with a Recorder wrapping the reference, to learn
    which inputs it needs; send those inputs to the student; then run the
    helper again with :func:`replay` of the student's values.
    """

    def __init__(self, function):
        self.function, self.inputs = function, []

    def __call__(self, t):
        self.inputs.append(t)
        return self.function(t)


def replay(values):
    """A callable returning ``values`` in order, one per call (the student's answers, replayed)."""
    iterator = iter(values)
    return lambda t: next(iterator)

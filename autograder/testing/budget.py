"""Time budgets for the grader's own work on a student's values (checks, pictures).

The grader computes on what students return (it integrates a shooting result,
draws a trajectory); a value chosen badly enough can make that work last for
hours. Each such piece of work runs under a budget of CPU seconds: a profiling
timer (``ITIMER_PROF``) raises :class:`OverBudget` in the grading process when
it runs out. Signals reach the main thread only, and grading always runs
there (``--jobs 1`` in the grading process itself, more jobs in the main
thread of each spawned process), so a budget asked for elsewhere is an error
rather than a silent absence of limit.
"""
import signal
import threading
import time
from contextlib import contextmanager


class OverBudget(BaseException):
    """The budget ran out (a BaseException: a check's own ``except Exception`` does not swallow it).

    Parameters
    ----------
    seconds : float
        The budget that ran out.
    """

    def __init__(self, seconds):
        super().__init__(f"stopped after {seconds:g} s")
        self.seconds = seconds


@contextmanager
def within(seconds):
    """Run the body under a budget of ``seconds`` of CPU time; :class:`OverBudget` past it.

    An enclosing budget keeps running: it is re-armed with what it has left.

    Parameters
    ----------
    seconds : float

    Raises
    ------
    RuntimeError
        Outside the main thread, where no signal can stop the body.
    """
    if threading.current_thread() is not threading.main_thread():
        raise RuntimeError("a time budget needs the main thread (grading runs there)")

    def expire(signum, frame):
        raise OverBudget(seconds)

    outer_left, _ = signal.getitimer(signal.ITIMER_PROF)
    previous = signal.signal(signal.SIGPROF, expire)
    started = time.process_time()
    signal.setitimer(signal.ITIMER_PROF, max(seconds, 1e-3) if outer_left == 0 else min(seconds, outer_left))
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.signal(signal.SIGPROF, previous)
        if outer_left:
            signal.setitimer(signal.ITIMER_PROF, max(outer_left - (time.process_time() - started), 1e-3))

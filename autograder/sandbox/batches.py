"""The batch loop of every process that runs student code, seen from the side that sends the calls.

What a call gave (:class:`CallResult`), what a batch gave (:class:`BatchResult`),
the faults a worker can meet and their messages, and :func:`serve_batches`, the
loop that sends batches to one running worker and reads its results, whatever
started it: the grader's confined workers (``session.py``) and the student's
self-check (``autograder/check/local.py``, on any system: standard library,
``wire`` and ``messages`` only here, nothing of /proc, fork or confinement),
with the settings such a process computes with.
"""
import signal
import time
from dataclasses import dataclass, field

from . import messages, wire

#: How JAX compiles in the sandbox (and, to share its compiled operations, for the reference):
#: single-threaded XLA, 64-bit, every program kept in the persistent compilation cache.
COMPILATION_ENVIRONMENT = {"JAX_PLATFORMS": "cpu", "JAX_ENABLE_X64": "1",
                           # LLVM's optimisations, and the MLIR fusion emitters (compiled fusion by fusion on a
                           # thread pool), cost more compile time than they save on these small programs.
                           "XLA_FLAGS": "--xla_cpu_multi_thread_eigen=false --xla_backend_optimization_level=0"
                                        " --xla_cpu_use_fusion_emitters=false",
                           "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0",
                           "JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES": "-1",
                           # Else the cache's folder is in the compile options, so in every key, and a
                           # program compiled for the reference would never match a student's.
                           "JAX_PERSISTENT_CACHE_ENABLE_XLA_CACHES": "none"}
OUTPUT_KEPT = 8 << 10
#: A call may take this many times its CPU time limit in wall-clock time, plus the margin
#: (seconds), before it is stopped as sleeping or blocked: a slow machine, or a neighbour
#: using the CPU, must not fail a correct submission.
WALL_FACTOR, WALL_MARGIN = 3.0, 10.0
#: Wall-clock seconds all the loads, calls and waits of one run of batches (a notebook's tests)
#: may take together: the reference's slowest notebook (the unicycle's) takes about 15 s of
#: calls, and each wait's own backstop bounds a sleeping student only per wait (hours, summed).
NOTEBOOK_WALL = 600.0


@dataclass
class CallResult:
    """What one call of a student function gave.

    Parameters
    ----------
    status : str
        ``ok``, ``error`` (it raised, or returned a value that cannot be read),
        ``missing`` (no such function), ``timeout`` (CPU time, or the wall-clock
        backstop), ``memory`` (the memory limit), ``crashed`` (the worker ended,
        sent what is not a result, or never started) or ``not run`` (a call it
        needs failed, or an earlier call of its case stopped the case).
    value : object
        The decoded return value when ``status`` is ``ok``.
    message : str
        For the feedback: the exception, or what happened to the process.
    raised : str or None
        When the call raised: the exception's type name, as the worker reported it.
    where : str or None
        When the call raised: where, as the worker reported it (``student_frame`` in calls.py).
    """

    status: str
    value: object = None
    message: str = ""
    raised: str = None
    where: str = None


@dataclass
class BatchResult:
    """Results of one batch: loading problems, and per case the results of its calls."""

    load_problems: list = field(default_factory=list)
    cases: list = field(default_factory=list)


class Ended(EOFError):
    """The worker process ended before sending every result (its keeper says how; the worker
    writes on the same pipe, so it could have written that line itself).

    Parameters
    ----------
    message : dict
        The keeper's ``ended`` message: the ``signal`` that killed the worker, or its exit ``code``.
    """

    def __init__(self, message):
        super().__init__()
        self.signal, self.code = message["signal"], message["code"]


class MemoryExceeded(Exception):
    """The worker's processes used more memory than allowed (and were stopped)."""


class CpuTimeExceeded(TimeoutError):
    """The worker's processes used more CPU time than the call's limit (and were stopped)."""


class NotebookTimeExceeded(TimeoutError):
    """The notebook's total wall-clock time (``NOTEBOOK_WALL``) ran out during the wait."""


class WallTimeExceeded(TimeoutError):
    """The call waited past the wall-clock backstop (sleeping or blocked) and was stopped."""

    def __init__(self, wall, cpu):
        super().__init__()
        self.wall, self.cpu = wall, cpu


#: The message of a test that the sandbox itself failed (no student code had run yet).
INTERNAL = ("the sandbox could not start a worker for this test: an internal error of the grader, "
            "not a fault of your code (ask for it to be graded again)")

#: What can go wrong while waiting for a worker's message: each costs the case it happens in.
FAULTS = (TimeoutError, EOFError, ValueError, KeyError, MemoryExceeded)


def backstop(cpu_seconds):
    """Wall-clock seconds a wait with a CPU time limit of ``cpu_seconds`` may last."""
    return WALL_FACTOR * cpu_seconds + WALL_MARGIN


def waiting(cpu_seconds, until, extra=0.0):
    """How long a wait may last, and what to raise when it does: its backstop (plus ``extra``
    seconds) or, when that comes first, the notebook's deadline ``until`` (``time.monotonic``).

    Returns
    -------
    seconds : float
    timeout : type
        ``TimeoutError``, or :class:`NotebookTimeExceeded`.
    """
    wait, left = backstop(cpu_seconds) + extra, until - time.monotonic()
    return (max(left, 0.0), NotebookTimeExceeded) if left < wait else (wait, TimeoutError)


@dataclass
class Connection:
    """What the batch loop needs of a running worker, however it was started.

    Parameters
    ----------
    batch_message : callable
        ``batch_message(spec, count)``: the line (:func:`messages.batch`) that starts a batch of
        ``count`` cases.
    send : callable
        Sends a line to the worker.
    next : callable
        ``next(limit, until)``: the worker's next message (:func:`messages.read`), awaited under a
        time limit and no later than the deadline ``until`` (see :func:`waiting`); raises one of
        ``FAULTS``.
    started : callable
        ``started(until)``: waits until the worker has started; raises one of ``FAULTS`` when it
        never does.
    output : callable
        What the worker has printed so far.
    """

    batch_message: object
    send: object
    next: object
    started: object
    output: object


def notebook_deadline():
    """The deadline (``time.monotonic``) of a notebook whose grading starts now: ``NOTEBOOK_WALL``
    seconds for all the batches of all its ``run_batches`` calls."""
    return time.monotonic() + NOTEBOOK_WALL


def run_all(batches, run_from, until=None):
    """Run every batch, a fresh worker taking over after each fault, until the deadline: once it
    has passed, every case not yet run is a time-out.

    Parameters
    ----------
    batches : list of dict
    run_from : callable
        ``run_from(position, results, until)``: runs from case ``position = (batch, case)`` in a
        new worker, filling ``results``, until the deadline ``until`` (``time.monotonic``);
        returns where the next worker goes on.
    until : float, optional
        The notebook's deadline (``time.monotonic``), shared by every call for the same notebook;
        default :func:`notebook_deadline`.

    Returns
    -------
    list of BatchResult
        One per batch.
    """
    results = [BatchResult() for _ in batches]
    until = notebook_deadline() if until is None else until
    position = (0, 0)
    while position[0] < len(batches):
        if time.monotonic() >= until:
            late = CallResult("timeout", message=f"not run: {_notebook_limit()} had passed")
            for batch in range(position[0], len(batches)):
                cases = batches[batch]["cases"][position[1] if batch == position[0] else 0:]
                results[batch].cases.extend(_finish_case([], case, late) for case in cases)
            break
        position = run_from(position, results, until)
    return results


def serve_batches(position, batches, results, connection, load_timeout, memory_mb, until):
    """Run batches from case ``position = (batch, case)`` through one worker, until the batches
    end or a fault stops the worker (which costs the case it happens in).

    Parameters
    ----------
    position : tuple of int
    batches : list of dict
        Each ``cases``, ``reference``, ``from_reference`` and ``given``.
    results : list of BatchResult
        Filled in place, one per batch.
    connection : Connection
    load_timeout : float
        CPU seconds the worker may take to load the student's definitions.
    memory_mb : float
        The memory limit, for the messages (0 where there is none).
    until : float
        The notebook's deadline (``time.monotonic``): no wait goes on past it.

    Returns
    -------
    tuple of int
        Where the next worker goes on.
    """
    batch, start = position
    for batch in range(batch, len(batches)):
        spec, result = batches[batch], results[batch]
        cases = spec["cases"]
        connection.send(connection.batch_message(spec, len(cases) - start))
        try:
            connection.started(until)
        except FAULTS as exc:
            failed = (_failure(exc, 0, "starting", memory_mb) if isinstance(exc, NotebookTimeExceeded)
                      else CallResult("crashed", message=INTERNAL))
            result.cases.extend(_finish_case([], case, failed) for case in cases[start:])
            return batch + 1, 0
        try:
            problems = messages.expect(connection.next(load_timeout, until), "loaded")["problems"]
        except FAULTS as exc:
            # Loading is shared by every case of a batch: when it fails, they all fail.
            failed = _failure(exc, load_timeout, "loading your definitions", memory_mb, connection.output())
            result.cases.extend(_finish_case([], case, failed) for case in cases[start:])
            return batch + 1, 0
        if start == 0:
            result.load_problems = _load_problems(problems)
        index, calls = start, []
        try:
            for index in range(start, len(cases)):
                calls = []
                connection.send(messages.case(cases[index]))  # only now: see messages
                for _ in cases[index]["calls"]:
                    calls.append(_call_result(messages.expect(connection.next(cases[index]["timeout"], until),
                                                              "result")))
                messages.expect(connection.next(5, until), "case_done")
                result.cases.append(calls)
        except FAULTS as exc:
            failed = _failure(exc, cases[index]["timeout"], "this call", memory_mb, connection.output())
            result.cases.append(_finish_case(calls, cases[index], failed))
            return (batch, index + 1) if index + 1 < len(cases) else (batch + 1, 0)
        start = 0
    return len(batches), 0


def _load_problems(problems):
    """The definitions that failed to load, as the worker reported them (checked by
    :func:`messages.read`), cut to a length the feedback can show."""
    return [{"names": [n[:100] for n in p["names"][:20]], "type": p["type"][:100], "message": p["message"][:300]}
            for p in problems[:100]]


def _call_result(message):
    """The :class:`CallResult` of a ``result`` message (checked by :func:`messages.read`)."""
    status = message["status"]
    if status == "ok":
        try:
            return CallResult("ok", wire.decode(message["value"]))
        except wire.DecodeError as exc:
            return CallResult("error", message=f"the returned value cannot be checked: {exc}")
    if status == "missing":
        return CallResult("missing", message="the function is not defined")
    if status == "skipped":
        return CallResult("not run", message="not run: a call whose result it needs failed")
    where = f" ({message['where']})" if message["where"] else ""
    text = f"{message['type']}: {message['message']}"
    return CallResult("error", message=f"{text}{where}{_cause(text)}"[:400], raised=message["type"][:100],
                      where=message["where"] and message["where"][:200])


#: Words of an error, or of a crashed worker's output, that say it could not start a thread.
_NO_THREAD = ("can't start new thread", "pthread_create", "Resource temporarily unavailable")


def _cause(text):
    """A hint at the cause an error's words show, if they show one."""
    return " (could not start a thread: process limit)" if any(w in text for w in _NO_THREAD) else ""


def _failure(exc, limit, during, memory_mb, output=""):
    """The result of a call (or a loading) that a fault stopped, saying what stopped it.

    Parameters
    ----------
    exc : Exception
        One of ``FAULTS``.
    limit : float
        The CPU time limit of the wait, in seconds.
    during : str
        What was running (``this call``, ``loading your definitions``).
    memory_mb : float
    output : str
        What the worker printed (a crash may say why there).

    Returns
    -------
    CallResult
    """
    if isinstance(exc, NotebookTimeExceeded):
        return CallResult("timeout", message=f"{during} was stopped: {_notebook_limit()} had passed")
    if isinstance(exc, MemoryExceeded):
        return CallResult("memory", message=f"{during} stopped: memory limit exceeded ({memory_mb:g} MB)")
    if isinstance(exc, CpuTimeExceeded):
        return CallResult("timeout", message=f"{during} timed out after {limit:g} s of CPU time (its time limit)")
    if isinstance(exc, WallTimeExceeded):
        return CallResult("timeout", message=f"{during} timed out after {exc.wall:.0f} s of waiting, having used "
                                             f"{exc.cpu:.1f} s of CPU time: it sleeps or is blocked (the wall-clock "
                                             f"limit is {backstop(limit):g} s)")
    if isinstance(exc, TimeoutError):
        return CallResult("timeout", message=f"{during} timed out after {backstop(limit):g} s (wall clock)")
    if isinstance(exc, Ended) and exc.signal is not None:
        name = signal.Signals(exc.signal).name if exc.signal in signal.Signals._value2member_map_ else exc.signal
        hint = {signal.SIGXCPU: " (the CPU time limit)",
                signal.SIGXFSZ: " (the limit on the size of files it writes)"}.get(exc.signal, _cause(output))
        # The worker writes on the keeper's pipe too, so it could have sent this line itself.
        return CallResult("crashed", message=f"{during} crashed: the worker process ended (reported: killed by "
                                             f"{name}){hint}")
    if isinstance(exc, Ended) and exc.code is not None:
        return CallResult("crashed", message=f"{during} ended the worker process (reported: exit status "
                                             f"{exc.code}; os._exit, or a crash){_cause(output)}")
    if isinstance(exc, EOFError):
        return CallResult("crashed", message=f"{during} ended the worker process abruptly "
                                             "(os._exit, a signal or a crash)")
    if isinstance(exc, wire.DecodeError):
        return CallResult("crashed", message=f"the worker sent something that is not a result: {exc}")
    return CallResult("crashed", message="the worker sent something that is not a result")


def _notebook_limit():
    return f"the notebook's total time limit ({NOTEBOOK_WALL:g} s of wall-clock time for all its tests)"


def _finish_case(calls, case, failed):
    """A case's results when ``failed`` stopped it: after the calls that returned (a fault at
    its end, once every call returned, takes the place of the last)."""
    calls = list(calls)[:len(case["calls"]) - 1]
    calls.append(failed)
    while len(calls) < len(case["calls"]):
        calls.append(CallResult("not run", message="not run: an earlier call in this test failed"))
    return calls

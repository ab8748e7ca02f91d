"""Loading a student's code and running its calls: what every process that runs student code does.

Standard library, ``wire`` and ``messages`` only, and nothing of confinement,
so that the sandbox's workers (``inside.py``) and the student's self-check (a
plain child process, on any system) run student code the same way. Trusted
chunks (the reference, the given code and drivers) arrive as compiled code
objects.
"""
import base64
import marshal
import sys
import traceback
import warnings

import messages
import wire

_FAILED = object()


def serve(student_chunks, stream, send):
    """Run batches read one JSON line at a time from ``stream``: the grader sends the next batch
    (and the reference code it needs, compiled) only when the previous one is done, and each
    case of a batch only when the previous case is.

    Parameters
    ----------
    student_chunks : list of dict
        The student's chunks (``cell``, ``line``, ``names``, ``source``), loaded afresh per batch.
    stream : binary file
        A ``batch`` message (:mod:`messages`), then its ``case`` messages, one a line; and so on.
    send : callable
        Sends one message's line (bytes).

    Raises
    ------
    wire.DecodeError
        When a line is not the message due (a fault of the grader's).
    """
    reference = {"__name__": "reference"}
    settings = process_settings()
    while True:
        begun = begin_batch(stream, student_chunks, reference, settings)
        if begun is None:
            break
        student, drivers, count, problems = begun
        send(messages.loaded(problems))
        for _ in range(count):
            # Only the calls stay: the student's code can reach nothing else of the line.
            run_case(messages.read_graders("case", stream.readline())["calls"], student, drivers, send)


def begin_batch(stream, student_chunks, reference, settings):
    """Read a batch's header and load its code: the student's namespace, the given functions and
    drivers as loaded, its number of cases and the loading's problems, or None at the end of the
    stream. The header (the trusted code it carries) is gone once this returns: no frame the
    student's calls can walk up to holds it."""
    line = stream.readline()
    if not line:
        return None
    restore(settings)  # what one batch's calls changed there, the next batch does not inherit
    header = messages.read_graders("batch", line)
    del line
    load(header.pop("reference"), reference, "<reference>")
    given = {"__name__": "given"}
    # Before the student's code runs: the given code's imports bind the real modules, not ones
    # the student's module-level code patched.
    load(header["given"], given, "<given>")
    student = {"__name__": "__main__"}  # afresh: names taken from the reference before are the student's again
    problems = load(student_chunks, student, "<cell {cell}>")
    for name in header["from_reference"]:
        if name in reference:
            student[name] = reference[name]
    drivers = link_given(header, given, student)
    return student, drivers, header["cases"], problems


def describe(exc):
    """Exception type and a one-line message, short."""
    if isinstance(exc, MemoryError):
        return {"type": "MemoryError", "message": "memory limit exceeded"}
    try:
        text = str(exc).strip().splitlines()
    except BaseException:  # a hostile __str__
        text = ["(the exception's message could not be read)"]
    return {"type": type(exc).__name__[:100], "message": (text[0] if text else "")[:300]}


def student_frame(exc):
    """Where in the student's code the exception was raised (cell and line), if there; first, when
    it was raised further in, inside reference code (the grader's run.py reads these words)."""
    frames = traceback.extract_tb(exc.__traceback__)
    for depth in range(len(frames) - 1, -1, -1):
        if frames[depth].filename.startswith("<cell"):
            where = f"{frames[depth].filename[1:-1]}, line {frames[depth].lineno}"
            if any(frame.filename == "<reference>" for frame in frames[depth + 1:]):
                return "inside the reference code standing in for your other functions, called from " + where
            return where
    return None


def load(chunks, namespace, filename):
    """Run chunks in a namespace: the student's from source, trusted ones from their compiled code."""
    problems = []
    for chunk in chunks:
        try:
            if "code" in chunk:  # compiled by the grader: no source text comes here
                code = marshal.loads(base64.b64decode(chunk["code"]))
            else:
                code = compile("\n" * (chunk["line"] - 1) + chunk["source"],
                               filename.format(cell=chunk["cell"] + 1), "exec")
            exec(code, namespace)
        except BaseException as exc:  # SystemExit too: a definition must not end the batch
            problems.append({"names": chunk["names"], **describe(exc)})
    return problems


class Skipped(Exception):
    """An argument is the result of an earlier call that failed."""


def resolve(arg, results):
    """An argument: plain data, or (part of) the result of an earlier call of the case."""
    if isinstance(arg, dict) and "result_of" in arg:
        value = results[arg["result_of"]]
        if value is _FAILED:
            raise Skipped
        for i in arg.get("item", []):
            value = value[i]
        return value
    return wire.decode(arg)


def link_given(header, given, student):
    """Bind the graded names the given code and drivers read (``given``, loaded with module globals
    of their own: their own imports and constants) to the student's, and put what they define into
    the student's namespace.

    Parameters
    ----------
    header : dict
        The ``batch`` message (``given_reads``, ``given_exports``).
    given : dict
        The given code's namespace, already loaded.
    student : dict
        The student's namespace.

    Returns
    -------
    dict
        The given functions by name, as loaded: what a case's call of one of them runs, whatever
        the student's code later puts in its own namespace under that name.
    """
    for name in header["given_reads"]:
        if name in student:
            given[name] = student[name]
    exports = {name: given[name] for name in header["given_exports"] if name in given}
    student.update(exports)
    return exports


def process_settings():
    """numpy's error handling, the warning filters and jax's flags, as the worker starts."""
    import numpy
    jax = sys.modules.get("jax")
    return numpy.geterr(), list(warnings.filters), dict(jax.config.values) if jax else {}


def restore(settings):
    """Put back numpy's error handling, the warning filters and jax's flags."""
    import numpy
    errors, filters, flags = settings
    numpy.seterr(**errors)
    warnings.filters[:] = filters
    if flags:
        config = sys.modules["jax"].config
        for name, value in flags.items():
            if config.values.get(name) != value:
                try:
                    config.update(name, value)
                except Exception:  # a flag that cannot change any more stays as it is
                    pass


def run_case(calls, student, drivers, send):
    """Run the calls of one case, sending one message per call and one at the end; a call of a
    given function or driver runs the one in ``drivers``, never a name the student rebound."""
    results = []
    for call in calls:
        function = drivers.get(call["function"]) or student.get(call["function"])
        if not callable(function):
            send(messages.missing())
            results.append(_FAILED)
            continue
        try:
            args = [resolve(a, results) for a in call["args"]]
            kwargs = {k: resolve(v, results) for k, v in call.get("kwargs", {}).items()}
            value = function(*args, **kwargs)
            line = messages.result(value)  # before the value counts as a result: encoding it may fail
            results.append(value)
            send(line)
        except Skipped:
            results.append(_FAILED)
            send(messages.skipped())
        except BaseException as exc:
            results.append(_FAILED)
            send(messages.error(describe(exc), student_frame(exc)))
    send(messages.case_done())

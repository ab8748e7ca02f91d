"""The messages between the grader and a process that runs student code, defined once.

The grader sends a worker one ``setup`` (the student's chunks, where it works, its
limits), then one ``batch`` at a time (how many cases follow, the trusted code they
need) and that batch's cases, one ``case`` (its calls) at a time: the next only
after the worker's ``case_done``, so that the worker never holds the arguments of a
case it has not reached (a later case's input may be an earlier one's answer). The
worker (and its keeper) answer with ``started``, ``loaded``, one ``result`` per call,
``case_done`` after each case, and ``ended`` when the worker ended early.
:data:`TO_WORKER` and :data:`FROM_WORKER` give each message's fields and their types.

Senders build messages with the constructors here, each returning the JSON line
that crosses the pipe; receivers read them with :func:`read_graders` (the
worker's side) and :func:`read` (the grader's), which refuse a line that is not exactly one
of these messages with :class:`wire.DecodeError`: what a worker sends is
hostile, and a forged or garbled message costs the case it came with. Both
sides import this module (the worker as a plain module beside ``wire.py``), so
it needs only the standard library and ``wire``.
"""
try:
    from . import wire
except ImportError:  # in a worker: a plain module beside wire.py, outside the grader's packages
    import wire

# Field types: a type, a tuple of types (``None`` for null), ``[kind]`` for a list of kind,
# ``{str: kind}`` for a string-keyed object of kind, or a dict of fields (a name ending in ``?``
# may be left out); ``object`` is any JSON (``wire`` decodes values later).
NUMBER = (int, float)
_CHUNK = {"cell": int, "names": [str]}
STUDENT_CHUNK = {**_CHUNK, "line": int, "source": str}
#: Trusted code (reference, given, drivers), compiled by the grader: base64 of a marshalled code object.
COMPILED_CHUNK = {**_CHUNK, "code": str}
#: An argument is ``wire``-encoded data, or ``{"result_of": k, "item": [i, ...]}``.
CALL = {"function": str, "args": [object], "kwargs?": {str: object}}
#: A case as the grader holds it: its calls, and their CPU time limit (which stays with the grader).
CASE = {"calls": [CALL], "timeout": NUMBER}
PROBLEM = {"names": [str], "type": str, "message": str}

TO_WORKER = {
    "setup": {"student": [STUDENT_CHUNK], "workdir": (str, None), "jax_cache": (str, None),
              "seed": (str, None), "memory_mb": (int, float, None)},
    "batch": {"cases": int, "reference": [COMPILED_CHUNK], "from_reference": [str],
              "given": [COMPILED_CHUNK], "given_reads": [str], "given_exports": [str]},
    "case": {"calls": [CALL]},
}

#: Keyed by event and, for a result, its status.
FROM_WORKER = {
    ("started", None): {"pid": int},
    ("loaded", None): {"problems": [PROBLEM]},
    ("result", "ok"): {"value": object},
    ("result", "error"): {"type": str, "message": str, "where": (str, None)},
    ("result", "missing"): {},
    ("result", "skipped"): {},
    ("case_done", None): {},
    ("ended", None): {"signal": (int, None), "code": (int, None)},
}


# -- the grader's messages ----------------------------------------------------------------------

def setup(student, workdir=None, jax_cache=None, seed=None, memory_mb=None):
    """The first line a worker reads.

    Parameters
    ----------
    student : list of dict
        The student's chunks (``cell``, ``line``, ``names``, ``source``).
    workdir, jax_cache, seed : str, optional
        The worker's folder, its compilation cache, and the cache's seed folder
        (the confined worker's; None for the self-check's).
    memory_mb : float, optional
        The worker's address-space limit.

    Returns
    -------
    bytes
    """
    return _line("setup", {"student": student, "workdir": workdir, "jax_cache": jax_cache, "seed": seed,
                           "memory_mb": memory_mb})


def batch(count, reference=(), from_reference=(), given=(), given_reads=(), given_exports=()):
    """The line that starts a batch: its trusted code, and how many ``case`` lines follow.

    Parameters
    ----------
    count : int
        The number of cases the grader sends next, each with :func:`case`.
    reference, given : list of dict
        Compiled chunks (see :data:`COMPILED_CHUNK`) for the reference namespace and for
        the given code's own namespace.
    from_reference : list of str
        Names the student's namespace takes from the reference namespace.
    given_reads, given_exports : list of str
        The globals the given code reads from the student's namespace, and the names it puts there.

    Returns
    -------
    bytes
    """
    return _line("batch", {"cases": count, "reference": list(reference),
                           "from_reference": list(from_reference), "given": list(given),
                           "given_reads": list(given_reads), "given_exports": list(given_exports)})


def case(spec):
    """The line of one case of a batch: its calls, sent after the previous case's ``case_done``.

    Parameters
    ----------
    spec : dict
        The case (see :data:`CASE`); its ``timeout`` is the grader's and stays there.

    Returns
    -------
    bytes
    """
    _check(spec, CASE, "case")
    return _line("case", {"calls": list(spec["calls"])})


def _line(kind, message):
    _check(message, TO_WORKER[kind], kind)  # a grader's bug shows here, not as a worker's fault
    return wire.dumps(message)


def read_graders(kind, line):
    """The grader's ``kind`` message (``setup``, ``batch`` or ``case``) in ``line``: the worker's side.

    Raises
    ------
    wire.DecodeError
        When the line is not a message of that kind.
    """
    return _check(wire.loads(line), TO_WORKER[kind], kind)


# -- the worker's messages ----------------------------------------------------------------------

def started(pid):
    """The keeper's report that the worker ``pid`` runs (bytes)."""
    return _event("started", pid=pid)


def loaded(problems):
    """The student's code is loaded; ``problems`` lists the chunks that raised (see :data:`PROBLEM`)."""
    return _event("loaded", problems=problems)


def result(value):
    """The line of a call that returned ``value``.

    A value whose line would exceed ``wire.MAX_MESSAGE`` (long strings, say) is sent
    as a ``too_large`` note instead, which ``wire.decode`` refuses.

    Raises
    ------
    Exception
        Whatever the value's own methods raise while it is encoded.
    """
    line = wire.dumps({"event": "result", "status": "ok", "value": wire.encode(value)})
    return line if len(line) <= wire.MAX_MESSAGE else _event("result", status="ok", value=wire.too_large())


def error(described, where):
    """The line of a call that raised: ``described``, the exception's ``type`` and ``message``
    (``calls.describe``); ``where``, the cell and line of the student's code it came from, or None."""
    return _event("result", status="error", type=described["type"], message=described["message"], where=where)


def missing():
    """The line of a call of a function the student's namespace does not hold."""
    return _event("result", status="missing")


def skipped():
    """The line of a call not made: an argument is the result of an earlier call that failed."""
    return _event("result", status="skipped")


def case_done():
    """The line after the last call of a case."""
    return _event("case_done")


def ended(signal=None, code=None):
    """The keeper's report that the worker ended early: killed by ``signal``, or exited with ``code``."""
    return _event("ended", signal=signal, code=code)


def _event(event, **fields):
    return wire.dumps({"event": event, **fields})


def read(line):
    """A worker's message (the grader's side).

    Parameters
    ----------
    line : bytes
        One line from the worker, without its newline.

    Returns
    -------
    dict
        One of :data:`FROM_WORKER`, its ``event`` (and ``status``) included.

    Raises
    ------
    wire.DecodeError
        When the line is not JSON, over the size limit, of an unknown event or
        status, or has a field missing, of the wrong type, or unknown.
    """
    message = wire.loads(line)
    event, status = message.get("event"), message.get("status")
    named = isinstance(event, str) and isinstance(status, (str, type(None)))  # else unhashable, perhaps
    fields = FROM_WORKER.get((event, status if event == "result" else None)) if named else None
    if fields is None:
        raise wire.DecodeError("a message of no known kind")
    heading = {"event": str, "status": str} if event == "result" else {"event": str}
    return _check(message, {**heading, **fields}, event)


def expect(message, event):
    """``message`` (from :func:`read`) when it is the ``event`` due now.

    Raises
    ------
    wire.DecodeError
        When it is another.
    """
    if message["event"] != event:
        raise wire.DecodeError(f"a message out of step (a {message['event']} message where {event} was due)")
    return message


def _check(message, kind, name):
    problem = _problem(message, kind)
    if problem:
        raise wire.DecodeError(f"a malformed {name} message ({problem})")
    return message


def _problem(value, kind, where="the message"):
    """What is wrong with ``value`` as a ``kind`` (the field types above), or None."""
    if kind is object:
        return None
    if isinstance(kind, tuple):
        return None if any(_problem(value, k, where) is None for k in kind) else f"{where} is of the wrong type"
    if kind is None:
        return None if value is None else f"{where} is not null"
    if isinstance(kind, list):
        if not isinstance(value, list):
            return f"{where} is not a list"
        return next((p for p in (_problem(v, kind[0], f"an item of {where}") for v in value) if p), None)
    if isinstance(kind, dict):
        if not isinstance(value, dict):
            return f"{where} is not an object"
        if str in kind:
            return next((p for p in (_problem(v, kind[str], f"an entry of {where}") for v in value.values()) if p),
                        None)
        fields = {name.rstrip("?"): (name.endswith("?"), k) for name, k in kind.items()}
        unknown = [n for n in value if n not in fields]
        missing = [n for n, (optional, _) in fields.items() if n not in value and not optional]
        if unknown or missing:
            # Names only of the protocol's own fields: an unknown one is the sender's text.
            return f"a field is unknown in {where}" if unknown else f"field {missing[0]!r} is missing in {where}"
        return next((p for p in (_problem(value[n], k, f"field {n!r}") for n, (_, k) in fields.items()
                                 if n in value) if p), None)
    if kind is int or kind is float:
        ok = isinstance(value, kind) and not isinstance(value, bool)
        return None if ok else f"{where} is not a number" if kind is float else f"{where} is not a whole number"
    return None if isinstance(value, kind) else f"{where} is not a {kind.__name__}"

"""What the feedback shows of results from a worker that held reference code.

The worker must execute the reference code that stands in for a student's other
functions (and the hidden drivers), so the student's code can read it; whatever
free text comes back from that worker (an exception's type name and message, the
place it names) could carry it out, a few hundred characters a test. Such results
are shown here by what the grader can bound: a built-in exception type or none,
a cell and line, and at most a few numbers of a few digits each.
"""
import builtins
import itertools
import re
from dataclasses import replace

#: Exception type names shown as they are: Python's own (a student's class of the same name is
#: shown by that name too; the choice among these is all it says).
BUILTIN_EXCEPTIONS = frozenset(name for name, value in vars(builtins).items()
                               if isinstance(value, type) and issubclass(value, BaseException))
#: How many numbers of a check's message are shown (each of at most 6 digits, or rounded to 4).
NUMBERS_SHOWN = 8
#: How many definitions that failed to load are named (which ones is what the worker chooses:
#: a few bytes, however many definitions the student writes).
LOAD_NOTES_SHOWN = 5

_WHERE = re.compile(r"(inside the reference code standing in for your other functions, called from )?"
                    r"cell (\d{1,4}), line (\d{1,6})")
_NUMBER = re.compile(r"(?<![\w.])[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def reason(names, earlier):
    """Why the messages of a test's exceptions are not shown.

    Parameters
    ----------
    names : sequence of str
        The reference functions the submission's workers had received.
    earlier : bool
        They came with an earlier test (kept, possibly, in the worker or its cache), not this one.

    Returns
    -------
    str
    """
    held = (f"an earlier test of this submission ran with the reference's {', '.join(names)}, which your "
            "code could have kept" if earlier else f"this test ran with the reference's {', '.join(names)}")
    return f"{held}; to see the message, run your function yourself on inputs like these"


def exception_type(name):
    """An exception's type as the feedback may show it: a built-in's name, else a phrase."""
    return name if name in BUILTIN_EXCEPTIONS else "an exception whose type is not a Python built-in"


def place(where):
    """The cell and line a worker reported (and whether inside the reference code), or "" when
    the report is not of that form."""
    match = _WHERE.fullmatch(where or "")
    return f" ({match.group(0)})" if match else ""


def withhold(results, why):
    """A case's call results with every exception's message replaced by ``why``.

    Parameters
    ----------
    results : list of autograder.sandbox.batches.CallResult
    why : str
        From :func:`reason`.

    Returns
    -------
    list of autograder.sandbox.batches.CallResult
        Errors read ``<type> (cell N, line M); its message is not shown: <why>``; other results
        unchanged (their messages are the grader's own).
    """
    return [replace(r, message=f"{exception_type(r.raised)}{place(r.where)}; its message is not shown: {why}")
            if r.raised is not None else r for r in results]


def load_notes(problems, chunks, why):
    """Notes on the definitions that failed to load, without the worker's free text.

    The worker reports the failures, so it chooses what they say: here each
    names one of the student's own statements (the grader's extraction), exactly,
    in notebook order and once, at most :data:`LOAD_NOTES_SHOWN` of them; a built-in
    exception type or none.

    Parameters
    ----------
    problems : list of dict
        ``names``, ``type``, ``message`` as the worker reported them.
    chunks : list of list of str
        The names each of the student's statements defines, in notebook order.
    why : str

    Returns
    -------
    list of str
    """
    reported = {tuple(p["names"]): p["type"] for p in problems}
    failed = [names for names in dict.fromkeys(tuple(c) for c in chunks) if names in reported]
    notes = [f"Running the definition of {', '.join(names) or 'a statement'} failed: "
             f"{exception_type(reported[names])}; its message is not shown: {why}"
             for names in failed[:LOAD_NOTES_SHOWN]]
    if len(failed) > LOAD_NOTES_SHOWN:
        notes.append("More definitions failed to load; they are not listed.")
    return notes


def bound_numbers(text):
    """``text`` with its first :data:`NUMBERS_SHOWN` numbers kept (those of more than 6 digits
    rounded to 4 significant ones) and the rest as "…"."""
    count = itertools.count()

    def shown(match):
        if next(count) >= NUMBERS_SHOWN:
            return "…"
        number = match.group(0)  # digits past a float's range read as inf
        return number if sum(c.isdigit() for c in number) <= 6 else f"{float(number):.4g}"
    return _NUMBER.sub(shown, text)

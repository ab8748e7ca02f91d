"""Plain data across the process boundary: JSON lines, never pickle.

Numbers, booleans, None, strings, lists, tuples, string-keyed dicts, numpy
arrays (and anything ``numpy.asarray`` turns into a numeric array, such as JAX
arrays; they cross as float64) and ``numpy.polynomial.Polynomial`` cross;
anything else becomes a note naming its type. Non-finite floats are spelled
out so that JSON stays strict. Both sides import this module, so it needs only
the standard library and numpy.

What comes back from a worker is hostile: :func:`loads` and :func:`decode`
bound the size and depth of what they accept, and anything malformed raises
:class:`DecodeError`, which costs the one call it came with.
"""
import builtins
import json
import math

import numpy as np

MAX_DEPTH = 8
#: Numbers (and strings, in units of 16 characters) one value may hold. The largest value a
#: correct submission returns in the hidden tests holds 2001 numbers (the example
#: full-marks submission, measured); 25 times that leaves room for other correct styles.
MAX_NUMBERS = 50_000
#: Bytes of one message. The largest a correct submission sends is 38.9 kB (measured as
#: above); 2 MB is 54 times that (and holds MAX_NUMBERS numbers in any notation), and
#: parsing 2 MB of JSON costs the grader at most a few tens of MB, whatever its shape.
MAX_MESSAGE = 2 << 20
MAX_STRING = 10_000
#: Type names an unsupported value may be named by when it comes back: the worker writes the
#: name, and feedback shows it, so any other (a class the student named) reads "unknown type".
SHOWN_TYPES = frozenset(name for name, value in vars(builtins).items() if isinstance(value, type)) | {
    "structure nested too deeply", "complex array", "function", "builtin_function_or_method", "method",
    "generator", "module", "NoneType", "ellipsis", "Figure", "Axes", "OptimizeResult", "OdeSolution",
    "OdeResult", "PPoly", "CubicSpline", "ShapedArray", "DynamicJaxprTracer", "JVPTracer", "BatchTracer"}


class DecodeError(ValueError):
    """What came back is not a value :func:`encode` makes, or it is over a size limit."""


class _Budget:
    """Counts the numbers a value holds; spending past ``MAX_NUMBERS`` raises ``_OverBudget``."""

    def __init__(self):
        self.left = MAX_NUMBERS

    def spend(self, count):
        self.left -= count
        self.check(0)

    def check(self, count):
        """Raise now if ``count`` more numbers would not fit."""
        if count > self.left:
            raise _OverBudget


class _OverBudget(Exception):
    """The value holds more than ``MAX_NUMBERS`` numbers."""


def _float(x):
    x = float(x)
    return x if math.isfinite(x) else {"float": repr(x)}


def _string_cost(text):
    return 1 + len(text) // 16


def encode(value):
    """Turn a value into JSON-ready plain data.

    Parameters
    ----------
    value : object

    Returns
    -------
    object
        Built from dict, list, str, int, float, bool and None only; a value
        holding more than ``MAX_NUMBERS`` numbers becomes a ``too_large`` note
        instead, which :func:`decode` refuses.
    """
    try:
        return _encode(value, 0, _Budget())
    except _OverBudget:
        return too_large()


def _encode(value, depth, budget):
    if depth > MAX_DEPTH:
        return {"unsupported": "structure nested too deeply"}
    if isinstance(value, str):
        value = value[:MAX_STRING]
        budget.spend(_string_cost(value))
        return value
    budget.spend(1)
    if value is None or isinstance(value, bool):
        return value
    if isinstance(value, (int, np.integer)) and not isinstance(value, np.bool_):
        return int(value) if abs(int(value)) < 2**63 else _float(value)
    if isinstance(value, (float, np.floating)):
        return _float(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.polynomial.Polynomial):
        return {key: _encode(np.asarray(part, dtype=float), depth + 1, budget)
                for key, part in (("polynomial", value.coef), ("domain", value.domain), ("window", value.window))}
    if isinstance(value, Unsupported):  # a decoded value encodes back as it came
        return {"unsupported": value.what}
    if isinstance(value, (list, tuple)):
        budget.check(len(value))  # before the items: a long sequence is refused at once
        return {"tuple" if isinstance(value, tuple) else "list": [_encode(v, depth + 1, budget) for v in value]}
    if isinstance(value, dict):
        budget.check(len(value))
        return {"dict": {str(k)[:MAX_STRING]: _encode(v, depth + 1, budget) for k, v in list(value.items())}}
    try:
        array = np.asarray(value)
    except Exception:
        array = None
    if array is not None and array.dtype.kind in "biuf":
        budget.spend(array.size)
        return {"array": [_float(x) for x in array.astype(float).ravel()], "shape": list(array.shape)}
    if array is not None and array.dtype.kind == "c":
        return {"unsupported": "complex array"}
    return {"unsupported": type(value).__name__[:100]}


def too_large():
    """The note that stands for a value over ``MAX_NUMBERS`` numbers (:func:`decode` refuses it)."""
    return {"too_large": MAX_NUMBERS}


class Unsupported:
    """Stands for a value of a type that does not cross (its type name is kept)."""

    def __init__(self, what):
        self.what = what

    def __repr__(self):
        return f"<{self.what}>"


def _decode_float(x):
    if isinstance(x, dict) and isinstance(x.get("float"), str) and len(x["float"]) < 8:
        return float(x["float"])
    if isinstance(x, (int, float)) and not isinstance(x, bool):
        return float(x)
    raise DecodeError("an array holds something that is not a number")


def _shape(shape, size):
    if not (isinstance(shape, list) and len(shape) <= 32
            and all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in shape)
            and math.prod(shape) == size):
        raise DecodeError("an array's shape does not match its values")
    return shape


def decode(data):
    """Rebuild a value from what :func:`encode` produced.

    Parameters
    ----------
    data : object
        Parsed JSON, from a process that may be hostile.

    Returns
    -------
    object
        Numbers, strings, lists, tuples, dicts, ``numpy.ndarray`` of float64,
        ``Polynomial`` or :class:`Unsupported`.

    Raises
    ------
    DecodeError
        When ``data`` is malformed, nested deeper than ``encode`` nests, or
        holds more than ``MAX_NUMBERS`` numbers.
    """
    try:
        return _decode(data, 0, _Budget())
    except _OverBudget:
        pass
    except DecodeError:
        raise
    except (TypeError, ValueError, KeyError, AttributeError, OverflowError) as exc:
        raise DecodeError(f"a malformed value ({type(exc).__name__})") from None
    raise DecodeError(f"it holds more than {MAX_NUMBERS} numbers, too many to check "
                      "(the correct answers of these tests hold a few thousand at most)")


def _decode(data, depth, budget):
    if depth > MAX_DEPTH + 1:
        raise DecodeError("the value is nested too deeply")
    if isinstance(data, str):
        budget.spend(_string_cost(data))
        return data
    budget.spend(len(data["array"]) if isinstance(data, dict) and isinstance(data.get("array"), list) else 1)
    if data is None or isinstance(data, (bool, int, float)):
        return data
    if not isinstance(data, dict) or len(data) > 3:
        raise DecodeError("not a value the sandbox encodes")
    if "too_large" in data:
        raise _OverBudget
    if "float" in data:
        return _decode_float(data)
    if "array" in data:
        flat = np.array([_decode_float(x) for x in data["array"]], dtype=float)
        return flat.reshape(_shape(data["shape"], flat.size))
    for kind, build in (("tuple", tuple), ("list", list)):
        if kind in data:
            if not isinstance(data[kind], list):
                raise DecodeError(f"a {kind} that is not a list")
            return build(_decode(v, depth + 1, budget) for v in data[kind])
    if "dict" in data:
        return {str(k): _decode(v, depth + 1, budget) for k, v in data["dict"].items()}
    if "polynomial" in data:
        return np.polynomial.Polynomial(*[_decode(data[k], depth + 1, budget)
                                          for k in ("polynomial", "domain", "window")])
    named = data.get("unsupported")
    return Unsupported(named if isinstance(named, str) and named in SHOWN_TYPES else "unknown type")


def dumps(message):
    """One message as a JSON line (bytes)."""
    return (json.dumps(message, allow_nan=False, separators=(",", ":")) + "\n").encode()


def loads(line):
    """Parse one JSON line into a message (a dict).

    Raises
    ------
    DecodeError
        When the line is over ``MAX_MESSAGE`` bytes, is not JSON, nests deeper
        than Python's parser allows, or is not an object.
    """
    if len(line) > MAX_MESSAGE:
        raise DecodeError(f"a message over the size limit ({MAX_MESSAGE} bytes)")
    try:
        message = json.loads(line)
    except (ValueError, RecursionError, UnicodeDecodeError) as exc:
        raise DecodeError(f"a message that is not JSON ({type(exc).__name__})") from None
    if not isinstance(message, dict):
        raise DecodeError("message is not an object")
    return message

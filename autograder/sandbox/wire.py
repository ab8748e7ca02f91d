"""Plain data across the process boundary: JSON lines, never pickle.

Numbers, booleans, None, strings, lists, tuples, string-keyed dicts, numpy
arrays (and anything ``numpy.asarray`` turns into a numeric array, such as JAX
arrays) and ``numpy.polynomial.Polynomial`` cross; anything else becomes a
note naming its type. Non-finite floats are spelled out so that JSON stays
strict. Both sides import this module, so it needs only the standard library
and numpy.
"""
import json
import math

import numpy as np

MAX_DEPTH = 8
MAX_ITEMS = 100_000


def _float(x):
    x = float(x)
    return x if math.isfinite(x) else {"float": repr(x)}


def encode(value, depth=0):
    """Turn a value into JSON-ready plain data.

    Parameters
    ----------
    value : object
    depth : int
        Nesting level so far (deep structures are cut off).

    Returns
    -------
    object
        Built from dict, list, str, int, float, bool and None only.
    """
    if depth > MAX_DEPTH:
        return {"unsupported": "structure nested too deeply"}
    if value is None or isinstance(value, (bool, str)):
        return value if not isinstance(value, str) else value[:10_000]
    if isinstance(value, (int, np.integer)) and not isinstance(value, np.bool_):
        return int(value) if abs(int(value)) < 2**63 else _float(value)
    if isinstance(value, (float, np.floating)):
        return _float(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.polynomial.Polynomial):
        return {"polynomial": encode(np.asarray(value.coef, dtype=float), depth + 1),
                "domain": encode(np.asarray(value.domain, dtype=float), depth + 1),
                "window": encode(np.asarray(value.window, dtype=float), depth + 1)}
    if isinstance(value, (list, tuple)):
        if len(value) > MAX_ITEMS:
            return {"unsupported": f"sequence of {len(value)} items"}
        return {"tuple" if isinstance(value, tuple) else "list": [encode(v, depth + 1) for v in value]}
    if isinstance(value, dict):
        return {"dict": {str(k): encode(v, depth + 1) for k, v in list(value.items())[:1000]}}
    try:
        array = np.asarray(value)
    except Exception:
        array = None
    if array is not None and array.dtype.kind in "biuf" and array.size <= MAX_ITEMS:
        flat = array.astype(float).ravel()
        return {"array": [_float(x) for x in flat], "shape": list(array.shape),
                "dtype": str(array.dtype)}
    if array is not None and array.dtype.kind == "c":
        return {"unsupported": "complex array"}
    return {"unsupported": type(value).__name__[:100]}


class Unsupported:
    """Stands for a value of a type that does not cross (its type name is kept)."""

    def __init__(self, what):
        self.what = what

    def __repr__(self):
        return f"<{self.what}>"


def _decode_float(x):
    return float(x["float"]) if isinstance(x, dict) else float(x)


def decode(data):
    """Rebuild a value from what :func:`encode` produced.

    Parameters
    ----------
    data : object

    Returns
    -------
    object
        Numbers, strings, lists, tuples, dicts, ``numpy.ndarray`` (with the
        original dtype name in its float64 values), ``Polynomial`` or
        :class:`Unsupported`.
    """
    if not isinstance(data, dict):
        return data
    if "float" in data:
        return _decode_float(data)
    if "array" in data:
        flat = np.array([_decode_float(x) for x in data["array"]], dtype=float)
        return flat.reshape(data["shape"])
    if "tuple" in data:
        return tuple(decode(v) for v in data["tuple"])
    if "list" in data:
        return [decode(v) for v in data["list"]]
    if "dict" in data:
        return {k: decode(v) for k, v in data["dict"].items()}
    if "polynomial" in data:
        return np.polynomial.Polynomial(decode(data["polynomial"]), decode(data["domain"]),
                                        decode(data["window"]))
    return Unsupported(data.get("unsupported", "unknown"))


def dumps(message):
    """One message as a JSON line (bytes)."""
    return (json.dumps(message, allow_nan=False, separators=(",", ":")) + "\n").encode()


def loads(line):
    """Parse one JSON line; ``ValueError`` when it is not one."""
    message = json.loads(line)
    if not isinstance(message, dict):
        raise ValueError("message is not an object")
    return message

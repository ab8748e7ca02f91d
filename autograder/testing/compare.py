"""Compare a student's value with the expected one, saying what is wrong without saying what is right."""
import numpy as np

from ..sandbox.wire import Unsupported

#: Polynomials of a higher degree are refused before any work on them (converting one of degree
#: 10^6 to the standard basis would take hours); no answer of the course comes near.
MAX_DEGREE = 1000


def _kind(value):
    if isinstance(value, Unsupported):
        return f"a {value.what} object"
    if isinstance(value, (tuple, list)):
        return f"a {type(value).__name__} of {len(value)} items"
    if isinstance(value, np.polynomial.Polynomial):
        return "a Polynomial"
    if value is None:
        return "None"
    if isinstance(value, str):
        return "a string"
    return f"an array of shape {np.shape(value)}"


def as_array(value):
    """The value as a float array, or None when it is not numeric."""
    if isinstance(value, (Unsupported, str, np.polynomial.Polynomial)) or value is None:
        return None
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None
    return array


def mismatch(got, want, rtol, atol):
    """Why ``got`` is not ``want`` within tolerances, or None when it is.

    Parameters
    ----------
    got : object
        The student's value (decoded plain data).
    want : object
        The expected value: a number, array, tuple/list of them, or ``Polynomial``.
    rtol, atol : float
        ``|got - want| <= atol + rtol |want|`` elementwise.

    Returns
    -------
    str or None
    """
    if isinstance(want, (tuple, list)):
        if isinstance(got, np.ndarray) and got.ndim >= 1:
            got = list(got)
        if not isinstance(got, (tuple, list)) or len(got) != len(want):
            return f"returned {_kind(got)} where {len(want)} items are expected"
        for i, (g, w) in enumerate(zip(got, want)):
            reason = mismatch(g, w, rtol, atol)
            if reason:
                return f"item {i}: {reason}"
        return None
    if isinstance(want, np.polynomial.Polynomial):
        if not isinstance(got, np.polynomial.Polynomial):
            return f"returned {_kind(got)} where a numpy.polynomial.Polynomial is expected"
        if got.degree() > MAX_DEGREE:
            return f"returned a polynomial of degree {got.degree()}, far more than this answer needs"
        got, want = got.convert().coef, np.trim_zeros(want.convert().coef, "b")
        got = np.pad(got, (0, max(len(want) - len(got), 0)))
        want = np.pad(want, (0, len(got) - len(want)))
    want = np.asarray(want, dtype=float)
    array = as_array(got)
    if array is None:
        return f"returned {_kind(got)} where an array of shape {want.shape} is expected"
    if array.shape != want.shape and not (want.size == 1 and array.size == 1):
        return f"returned an array of shape {array.shape} where shape {want.shape} is expected"
    array = array.reshape(want.shape)
    if not np.all(np.isfinite(array)):
        return "returned NaN or infinite values"
    error = np.abs(array - want)
    bound = atol + rtol * np.abs(want)
    if np.all(error <= bound):
        return None
    scale = np.max(np.abs(want)) or 1.0
    return f"values differ from the expected ones (largest error {np.max(error) / scale:.1e} relative to their size)"

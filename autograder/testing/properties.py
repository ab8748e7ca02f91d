"""Reasons for the common property checks, as ``reason(outcome, i)`` functions for ``per_call``."""
import numpy as np

from .compare import as_array, mismatch


def has_shape(*shapes):
    """The call returned arrays of these shapes (one shape, or one per returned item)."""
    def reason(outcome, i):
        value = outcome.student[i].value
        if len(shapes) == 1:
            array = as_array(value)
            if array is None or array.shape != shapes[0] and not (shapes[0] == () and array.size == 1):
                return f"should return an array of shape {shapes[0]}"
            return None if np.all(np.isfinite(array)) else "returned NaN or infinite values"
        if not isinstance(value, (tuple, list)) or len(value) != len(shapes):
            return f"should return {len(shapes)} items"
        for k, (item, shape) in enumerate(zip(value, shapes)):
            array = as_array(item)
            if array is None or array.shape != shape:
                return f"item {k} should be an array of shape {shape}"
        return None
    return reason


def equals(expected, rtol=1e-6, atol=1e-8):
    """The call returned a value that is known without the reference (a boundary value, a hand calculation)."""
    return lambda outcome, i: mismatch(outcome.student[i].value, expected, rtol, atol)

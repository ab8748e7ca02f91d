"""Plain data across the sandbox boundary."""
import json

import numpy as np
import pytest

from autograder.sandbox import wire


def same(a, b):
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if a is None or isinstance(a, str):
        return a == b
    return np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float), equal_nan=True) \
        and np.shape(a) == np.shape(b)


@pytest.mark.parametrize("value", [
    3, -2.5, True, None, "text", [1, 2.0], (1, (2, 3)), {"a": 1.5},
    np.arange(6.0).reshape(2, 3), np.float32(1.25), np.array([np.nan, np.inf, -np.inf]),
])
def test_round_trip(value):
    assert same(value, wire.decode(json.loads(wire.dumps({"v": wire.encode(value)}))["v"]))


def test_tuples_stay_tuples_and_polynomials_cross():
    poly = np.polynomial.Polynomial([1.0, 2.0, 3.0], domain=[0, 2])
    back = wire.decode(json.loads(json.dumps(wire.encode((poly, [1])))))
    assert isinstance(back, tuple) and isinstance(back[1], list)
    assert back[0] == poly


def test_objects_do_not_cross_only_their_type_name():
    class Sneaky:
        def __reduce__(self):
            raise AssertionError("never pickled")
    back = wire.decode(wire.encode(Sneaky()))
    assert isinstance(back, wire.Unsupported) and back.what == "Sneaky"


def test_jax_arrays_become_arrays():
    import jax.numpy as jnp
    back = wire.decode(wire.encode(jnp.array([1.0, 2.0])))
    assert isinstance(back, np.ndarray) and back.tolist() == [1.0, 2.0]


def test_messages_are_strict_json():
    line = wire.dumps({"v": wire.encode(float("nan"))})
    assert b"NaN" not in line
    with pytest.raises(ValueError):
        wire.loads(b"[1, 2]")

"""Plain data across the sandbox boundary."""
import json

import numpy as np
import pytest

from autograder.sandbox import messages, wire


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
    # A name the student chose is theirs to write (reference code, encoded): it is not shown.
    assert isinstance(back, wire.Unsupported) and back.what == "unknown type"
    assert wire.decode(wire.encode(object())).what == "object"
    assert wire.decode(wire.encode(iter(()))).what == "unknown type"  # tuple_iterator: not in the list
    assert wire.decode({"unsupported": ["not", "a", "name"]}).what == "unknown type"
    assert wire.encode((back, 1.0)) == wire.encode((wire.decode(wire.encode(Sneaky())), 1.0))  # encodes back as it came


def test_jax_arrays_become_arrays():
    import jax.numpy as jnp
    back = wire.decode(wire.encode(jnp.array([1.0, 2.0])))
    assert isinstance(back, np.ndarray) and back.tolist() == [1.0, 2.0]


def test_messages_are_strict_json():
    line = wire.dumps({"v": wire.encode(float("nan"))})
    assert b"NaN" not in line
    with pytest.raises(ValueError):
        wire.loads(b"[1, 2]")


def test_arrays_cross_as_float64_values_and_a_shape_only():
    data = wire.encode(np.arange(6, dtype=np.int16).reshape(2, 3))
    assert set(data) == {"array", "shape"}
    back = wire.decode(data)
    assert back.dtype == np.float64 and back.shape == (2, 3)


def test_a_value_at_the_number_limit_crosses_and_fits_in_one_message():
    values = np.random.default_rng(0).normal(size=wire.MAX_NUMBERS - 1) * 1e-300  # the longest reprs
    line = messages.result(values)
    assert len(line) <= wire.MAX_MESSAGE
    np.testing.assert_array_equal(wire.decode(wire.loads(line)["value"]), values)


@pytest.mark.parametrize("value", [np.zeros(int(1e8)), [list(range(100_000))] * 1000,
                                   {str(k): k for k in range(wire.MAX_NUMBERS + 1)},
                                   ["x" * 10_000] * 1_000, (np.zeros(30_000), np.zeros(30_000))],
                         ids=["huge_array", "huge_nesting", "huge_dict", "long_strings", "two_halves"])
def test_values_over_the_limit_are_refused_with_a_clear_message(value):
    line = messages.result(value)
    assert len(line) < 1000  # the worker sends a note, not the value
    with pytest.raises(wire.DecodeError, match="too many to check"):
        wire.decode(wire.loads(line)["value"])


def test_decode_counts_the_numbers_of_what_any_process_sends():
    with pytest.raises(wire.DecodeError, match="too many"):
        wire.decode({"list": [{"array": [0] * 30_000, "shape": [30_000]}] * 2})
    with pytest.raises(wire.DecodeError, match="too many"):
        wire.decode({"list": [0] * (wire.MAX_NUMBERS + 1)})


@pytest.mark.parametrize("data", [
    {"array": [1, "x"], "shape": [2]}, {"array": [1, 2], "shape": [3]}, {"array": [1, 2], "shape": "2"},
    {"array": [True], "shape": [1]}, {"list": 5}, {"tuple": {"a": 1}}, {"dict": [1]}, {"float": 3},
    {"float": "1" * 100}, ["a bare list"], {"polynomial": "x", "domain": 1, "window": 2},
    {"a": 1, "b": 2, "c": 3, "d": 4},
    json.loads("[" * 0 + '{"list":' * 20 + "1" + "}" * 20),
], ids=lambda d: str(d)[:30])
def test_malformed_data_raises_one_error_type(data):
    with pytest.raises(wire.DecodeError):
        wire.decode(data)


@pytest.mark.parametrize("line", [b"[" * 100_000, b'{"a": ' + b"1" * 5000 + b"}", b"\xff\xfe",
                                  b'{"a": "' + b" " * wire.MAX_MESSAGE + b'"}', b"{'a': 1}"],
                         ids=["deep", "huge_int", "not_utf8", "too_long", "not_json"])
def test_lines_that_are_not_messages_raise_one_error_type(line):
    with pytest.raises(wire.DecodeError):
        wire.loads(line)

"""The messages between the grader and its workers: built by one module, checked on both ends."""
import json
import re

import numpy as np
import pytest

from autograder.sandbox import messages, wire

CHUNK = {"cell": 0, "line": 1, "names": ["f"], "source": "def f():\n    return 1\n"}
CASE = {"calls": [{"function": "f", "args": [wire.encode(1.0)], "kwargs": {"n": {"result_of": 0, "item": [1]}}}],
        "timeout": 2.5}

#: Every message a worker sends, from its constructor, and what the grader reads.
SENT = [
    (messages.started(42), {"event": "started", "pid": 42}),
    (messages.loaded([{"names": ["f"], "type": "NameError", "message": "x"}]),
     {"event": "loaded", "problems": [{"names": ["f"], "type": "NameError", "message": "x"}]}),
    (messages.result((1, 2.0)), {"event": "result", "status": "ok", "value": wire.encode((1, 2.0))}),
    (messages.error({"type": "ValueError", "message": "bad"}, "cell 3, line 2"),
     {"event": "result", "status": "error", "type": "ValueError", "message": "bad", "where": "cell 3, line 2"}),
    (messages.missing(), {"event": "result", "status": "missing"}),
    (messages.skipped(), {"event": "result", "status": "skipped"}),
    (messages.case_done(), {"event": "case_done"}),
    (messages.ended(signal=9), {"event": "ended", "signal": 9, "code": None}),
]


@pytest.mark.parametrize("line, read", SENT, ids=[r["event"] + str(r.get("status", "")) for _, r in SENT])
def test_what_a_worker_sends_is_what_the_grader_reads(line, read):
    assert line.endswith(b"\n") and messages.read(line) == read


#: Lines a hostile worker may send: words of the error each raises.
FORGED = {
    "unknown event": ({"event": "hello"}, "a message of no known kind"),
    "no event": ({"status": "ok", "value": 1}, "a message of no known kind"),
    "unknown status": ({"event": "result", "status": "great"}, "a message of no known kind"),
    "an event that is not a string": ({"event": ["result"]}, "a message of no known kind"),
    "a status that is not a string": ({"event": "result", "status": {"ok": 1}}, "a message of no known kind"),
    "missing field": ({"event": "result", "status": "error", "type": "E", "message": "m"},
                      "field 'where' is missing in the message"),
    "unknown field": ({"event": "case_done", "extra": 1}, "a field is unknown in the message"),
    "wrong type": ({"event": "result", "status": "error", "type": 5, "message": "m", "where": None},
                   "field 'type' is not a str"),
    "null where a string is due": ({"event": "result", "status": "error", "type": "E", "message": None,
                                    "where": None}, "field 'message' is not a str"),
    "a boolean pid": ({"event": "started", "pid": True}, "field 'pid' is not a whole number"),
    "a problem of the wrong shape": ({"event": "loaded", "problems": [1]}, "an item of field 'problems' is not an object"),
    "a name that is not a string": ({"event": "loaded", "problems": [{"names": [5], "type": "E", "message": ""}]},
                                    "an item of field 'names' is not a str"),
}


@pytest.mark.parametrize("message, words", FORGED.values(), ids=list(FORGED))
def test_a_forged_message_is_refused_with_one_error_type(message, words):
    with pytest.raises(wire.DecodeError, match=re.escape(words)):
        messages.read(json.dumps(message).encode())


@pytest.mark.parametrize("message", [{"event": "x5e0a"}, {"event": "result", "status": "x5e0a"},
                                     {"event": "case_done", "x5e0a": 1}], ids=["event", "status", "field"])
def test_an_error_message_quotes_nothing_the_worker_wrote(message):
    """What a refused message says goes into feedback, where a worker that held reference code must
    not write (the attacker's forged event and status carried the reference's marshal bytes)."""
    with pytest.raises(wire.DecodeError) as refused:
        messages.read(json.dumps(message).encode())
    assert "5e0a" not in str(refused.value)


def test_an_error_message_is_short_whatever_the_worker_sends():
    with pytest.raises(wire.DecodeError) as refused:
        messages.read(json.dumps({"event": "x" * 100_000}).encode())
    assert len(str(refused.value)) < 200


def test_a_message_out_of_step_is_refused():
    message = messages.read(messages.case_done())
    assert messages.expect(message, "case_done") is message
    with pytest.raises(wire.DecodeError, match="a case_done message where result was due"):
        messages.expect(message, "result")


def test_the_graders_messages_are_read_back_by_the_worker():
    setup = messages.read_graders("setup", messages.setup([CHUNK], "/tmp/w", "/tmp/c", None, 4000))
    assert setup == {"student": [CHUNK], "workdir": "/tmp/w", "jax_cache": "/tmp/c", "seed": None, "memory_mb": 4000}
    assert messages.read_graders("setup", messages.setup([CHUNK]))["workdir"] is None  # the self-check's
    compiled = {"cell": 2, "names": ["g"], "code": "AAAA"}
    batch = messages.read_graders("batch", messages.batch(3, [compiled], ["g"], [compiled], ["f"], ["g"]))
    assert batch == {"cases": 3, "reference": [compiled], "from_reference": ["g"], "given": [compiled],
                     "given_reads": ["f"], "given_exports": ["g"]}
    assert messages.read_graders("batch", messages.batch(1))["reference"] == []
    # A case crosses alone, without the grader's time limit.
    assert messages.read_graders("case", messages.case(CASE)) == {"calls": CASE["calls"]}


@pytest.mark.parametrize("build, words", [
    (lambda: messages.case({"calls": []}), "field 'timeout' is missing in the message"),
    (lambda: messages.case({**CASE, "timeout": "10"}), "field 'timeout' is of the wrong type"),
    (lambda: messages.batch([CASE]), "field 'cases' is not a whole number"),  # the cases come one by one
    (lambda: messages.batch(1, [CHUNK]), "a field is unknown in an item of field 'reference'"),  # source, not compiled code
    (lambda: messages.setup([{**CHUNK, "names": "f"}]), "field 'names' is not a list"),
], ids=["case without a time limit", "time limit as text", "cases in the batch", "reference as source",
        "names as a string"])
def test_a_malformed_message_of_the_grader_is_refused_before_it_is_sent(build, words):
    with pytest.raises(wire.DecodeError, match=words):
        build()


def test_a_worker_refuses_a_line_that_is_not_the_message_due():
    with pytest.raises(wire.DecodeError, match="malformed batch message"):
        messages.read_graders("batch", messages.setup([CHUNK]))
    with pytest.raises(wire.DecodeError, match="malformed setup message"):
        messages.read_graders("setup", messages.batch(1))
    with pytest.raises(wire.DecodeError, match="malformed case message"):
        messages.read_graders("case", messages.batch(1))


def test_a_value_too_large_for_one_message_becomes_a_note():
    value = ["\x00" * 10_000] * 79  # under the number limit, but 4.7 MB of escaped text
    assert wire.encode(value) != wire.too_large()
    line = messages.result(value)
    assert len(line) < 1000 and messages.read(line)["value"] == wire.too_large()
    assert messages.read(messages.result(np.arange(3)))["value"]["shape"] == [3]

"""The sandbox: student code runs elsewhere, and a fault costs only the case it happens in."""
import os

import numpy as np
import pytest

from autograder.sandbox import session, wire
from autograder.sandbox.session import Sandbox

pytestmark = pytest.mark.sandbox


def chunk(source, names=(), cell=0):
    return {"cell": cell, "line": 1, "names": list(names), "source": source}


def case(function, *args, timeout=10):
    return {"calls": [{"function": function, "args": [wire.encode(a) for a in args]}], "timeout": timeout}


STUDENT = [
    chunk("import numpy as np\n", ["np"]),
    chunk("def double(x):\n    return 2 * np.asarray(x)\n", ["double"], cell=1),
    chunk("def spin():\n    while True:\n        pass\n", ["spin"], cell=2),
    chunk("def die():\n    import os\n    os._exit(1)\n", ["die"], cell=3),
    chunk("def leave():\n    import sys\n    sys.exit(0)\n", ["leave"], cell=4),
    chunk("def shout():\n    print('x' * 10**6)\n    return 1\n", ["shout"], cell=5),
    chunk("def cheat():\n    import solutions\n    return solutions\n", ["cheat"], cell=6),
    chunk("def fail():\n    raise ValueError('bad input')\n", ["fail"], cell=7),
    chunk("def obj():\n    return object()\n", ["obj"], cell=8),
]


@pytest.fixture(scope="module")
def sandbox():
    with Sandbox() as sb:
        yield sb


def statuses(batch):
    return [[r.status for r in c] for c in batch.cases]


def test_values_come_back_as_plain_data(sandbox):
    batch = sandbox.run(STUDENT, [case("double", np.arange(3.0))])
    np.testing.assert_array_equal(batch.cases[0][0].value, [0.0, 2.0, 4.0])


def test_faults_cost_only_their_own_case(sandbox):
    batch = sandbox.run(STUDENT, [case("spin", timeout=1), case("double", 1.0), case("die"),
                                  case("double", 2.0), case("leave"), case("fail"), case("nothing"),
                                  case("double", 3.0)])
    assert statuses(batch) == [["timeout"], ["ok"], ["crashed"], ["ok"], ["error"], ["error"],
                               ["missing"], ["ok"]]
    assert "timed out after 1 s" in batch.cases[0][0].message
    assert batch.cases[4][0].message.startswith("SystemExit")
    assert "ValueError: bad input" in batch.cases[5][0].message and "cell 8" in batch.cases[5][0].message
    assert [batch.cases[i][0].value for i in (1, 3, 7)] == [2.0, 4.0, 6.0]


def test_the_grader_and_the_solutions_cannot_be_imported(sandbox):
    batch = sandbox.run(STUDENT, [case("cheat")])
    assert batch.cases[0][0].status == "error" and "No module named 'solutions'" in batch.cases[0][0].message


def test_output_floods_neither_block_a_call_nor_fill_the_grader(sandbox):
    assert sandbox.run(STUDENT, [case("shout")]).cases[0][0].value == 1
    read, write = os.pipe()
    drain = session._OutputDrain(read)
    drain.start()
    for _ in range(100):
        os.write(write, b"x" * 10_000)
    os.close(write)
    drain.join(timeout=5)
    assert drain.text().startswith("x" * 8192) and drain.text().endswith("(991808 more bytes of output not kept)")


def test_objects_come_back_only_as_their_type_name(sandbox):
    value = sandbox.run(STUDENT, [case("obj")]).cases[0][0].value
    assert isinstance(value, wire.Unsupported) and value.what == "object"


def test_a_definition_that_fails_is_reported_and_the_rest_still_loads(sandbox):
    student = STUDENT + [chunk("import no_such_module\n", ["no_such_module"], cell=9)]
    batch = sandbox.run(student, [case("double", 1.0)])
    assert batch.load_problems[0]["type"] == "ModuleNotFoundError"
    assert batch.cases[0][0].value == 2.0


def test_a_definition_that_hangs_fails_every_case_with_a_time_out():
    with Sandbox(load_timeout=1) as sb:
        batch = sb.run([chunk("while True:\n    pass\n")], [case("double", 1.0), case("double", 2.0)])
    assert statuses(batch) == [["timeout"], ["timeout"]]


def test_references_fill_in_for_other_functions_and_given_code_uses_the_students(sandbox):
    reference = [chunk("def helper(x):\n    return x + 100\n", ["helper"])]
    student = [chunk("def helper(x):\n    return -1\n", ["helper"]),
               chunk("def uses(x):\n    return helper(x)\n", ["uses"])]
    given = [chunk("def wrapper(x):\n    return uses(x) * 2\n", ["wrapper"])]
    batch = sandbox.run(student, [case("uses", 1), case("wrapper", 1)], reference=reference,
                        from_reference=["helper"], given=given)
    assert [c[0].value for c in batch.cases] == [101, 202]


def test_results_can_feed_later_calls_of_the_same_case(sandbox):
    calls = [{"function": "double", "args": [wire.encode(1.5)]},
             {"function": "double", "args": [{"result_of": 0, "item": []}]}]
    batch = sandbox.run(STUDENT, [{"calls": calls, "timeout": 10}])
    assert [r.value for r in batch.cases[0]] == [3.0, 6.0]


CACHE_PROBE = [chunk("def cache_files():\n    import os, jax\n    folder = jax.config.jax_compilation_cache_dir\n"
                     "    return sorted(os.listdir(folder))\n", ["cache_files"]),
               chunk("def compile_something(x):\n    import jax\n    return float(jax.jit(lambda y: y * 3.5 + 1)(x))\n",
                     ["compile_something"])]


def test_compiled_programs_are_kept_for_the_next_batch_of_the_same_submission_only(tmp_path):
    seed = tmp_path / "seed"
    seed.mkdir()
    (seed / "jit_seeded-cache").write_bytes(b"")
    with Sandbox(seed_cache=seed) as first, Sandbox() as second:
        assert first.zygote is second.zygote  # one zygote serves every submission
        before = first.run(CACHE_PROBE, [case("cache_files")]).cases[0][0].value
        assert before == ["jit_seeded-cache"]
        assert first.run(CACHE_PROBE, [case("compile_something", 2.0)]).cases[0][0].value == 8.0
        after = first.run(CACHE_PROBE, [case("cache_files")]).cases[0][0].value
        assert any(name.startswith("jit__lambda") for name in after)
        assert second.run(CACHE_PROBE, [case("cache_files")]).cases[0][0].value == []


def test_zygotes_keep_and_reuse_one_font_list(tmp_path, monkeypatch):
    """matplotlib's font list is made by the first zygote (or setup.sh) and read by the later ones:
    rebuilding it cost each grading process 0.2-0.3 s."""
    monkeypatch.setattr(session, "FONT_CACHE", tmp_path / "matplotlib")
    fonts = []
    for _ in range(2):
        zygote = session.Zygote()
        try:
            assert zygote._readline() == "ready"
        finally:
            zygote.close()
        [font_list] = (tmp_path / "matplotlib").glob("fontlist-*.json")
        fonts.append(font_list.stat().st_mtime_ns)
    assert fonts[0] == fonts[1]


def test_a_dead_zygote_is_replaced(sandbox):
    sandbox.zygote.process.kill()
    sandbox.zygote.process.wait()
    assert sandbox.run(STUDENT, [case("double", 1.0)]).cases[0][0].value == 2.0


def test_batches_share_a_worker_each_with_a_fresh_student_namespace(sandbox):
    student = STUDENT + [
        chunk("def count():\n    import builtins\n    builtins.calls = getattr(builtins, 'calls', 0) + 1\n"
              "    return builtins.calls\n", ["count"]),
        chunk("def uses_triple(x):\n    return triple(x) + 1\n", ["uses_triple"]),
        chunk("def sees_triple():\n    return 'triple' in globals()\n", ["sees_triple"])]
    reference = [chunk("def triple(x):\n    return 3 * x\n", ["triple"])]

    def batch(*cases, **names):
        return {"cases": list(cases), "reference": reference if names else [],
                "from_reference": ["triple"] if names else [], "given": []}

    first, second, third = sandbox.run_batches(student, [
        batch(case("count"), case("sees_triple"), case("die"), case("count")),
        batch(case("uses_triple", 2), case("sees_triple"), case("count"), triple=True),
        batch(case("count"), case("sees_triple"))])
    # One worker until the crash; the next one serves the rest of the first batch and the later ones.
    assert [c[0].value for c in first.cases] == [1, False, None, 1] and first.cases[2][0].status == "crashed"
    assert [c[0].value for c in second.cases] == [7, True, 2]
    assert [c[0].value for c in third.cases] == [3, False]


def test_the_process_tree_is_the_same_from_children_lists_and_from_a_scan_of_proc(monkeypatch):
    import subprocess
    import time

    from autograder.sandbox import session
    shell = subprocess.Popen(["bash", "-c", "sleep 30 & bash -c 'sleep 30 & wait' & wait"])
    try:
        time.sleep(0.5)
        listed = sorted(session.process_tree(shell.pid))
        monkeypatch.setattr(session, "_CHILDREN_LISTED", False)
        assert sorted(session.process_tree(shell.pid)) == listed and len(listed) == 4
    finally:
        for pid in reversed(listed):
            subprocess.run(["kill", str(pid)])
        shell.wait()


def test_a_batch_does_not_inherit_the_settings_an_earlier_batch_changed(sandbox):
    student = [chunk("def spoil():\n    import jax, numpy\n    jax.config.update('jax_enable_x64', False)\n"
                     "    numpy.seterr(all='raise')\n    return 0\n", ["spoil"]),
               chunk("def settings():\n    import jax, numpy\n"
                     "    return [bool(jax.config.jax_enable_x64), numpy.geterr()['divide']]\n", ["settings"])]
    plain = {"reference": [], "from_reference": [], "given": []}
    first, second = sandbox.run_batches(student, [{"cases": [case("spoil"), case("settings")], **plain},
                                                  {"cases": [case("settings")], **plain}])
    assert first.cases[1][0].value == [False, "raise"]  # within a batch, as in one process
    assert second.cases[0][0].value == [True, "warn"]

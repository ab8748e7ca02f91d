"""The sandbox's protocol with its workers: limits that a worker cannot dodge, faults that cost
their own case only, and nothing of the reference's source in a process that runs student code."""
import json
import os
import subprocess
import sys
import textwrap
import time

import nbformat
import pytest

from autograder.assign.solved import solve_notebook
from autograder.catalog import BY_STEM, REPO_ROOT
from autograder.check.local import LocalRunner
from autograder.grade.hidden import hidden_tests
from autograder.grade.references import given_chunks, reference_chunks
from autograder.grade.runner import grade_notebook
from autograder.sandbox import batches, wire
from autograder.sandbox.session import Sandbox
from autograder.testing.run import qualified_name
from hostile_code import PIPES

pytestmark = pytest.mark.sandbox

UNICYCLE = BY_STEM["unicycle_optimal_control"]


def chunk(source, names=(), cell=0):
    return {"cell": cell, "line": 1, "names": list(names), "source": textwrap.dedent(source)}


def case(function, *args, timeout=10):
    return {"calls": [{"function": function, "args": [wire.encode(a) for a in args]}], "timeout": timeout}


def timed(sandbox, student, cases, **kwargs):
    started = time.monotonic()
    batch = sandbox.run(student, cases, **kwargs)
    return batch, time.monotonic() - started


@pytest.fixture(scope="module")
def sandbox():
    with Sandbox() as sb:
        yield sb


# -- memory: watched on a timer, for the whole tree ---------------------------------------------

HOARD = chunk(PIPES + '''
def hoard(megabytes, children):
    """Hold memory in this process and in children, while a helper process keeps every pipe busy."""
    import os, time
    keep_pipes_busy()
    time.sleep(0.5)  # the helper is busy first
    for _ in range(children):
        if os.fork() == 0:
            held = b"x" * (megabytes << 20)
            time.sleep(60)
            os._exit(0)
    held = b"x" * (megabytes << 20)
    time.sleep(60)

def small():
    return 7
''', ["write_on_every_pipe", "keep_pipes_busy", "hoard", "small"])


def test_memory_is_checked_on_a_timer_whatever_the_pipe_carries_and_bounds_the_whole_tree():
    # Four processes of 250 MB each, under a limit of 600 MB for the tree: each alone is well
    # under it (and under the address-space limit), and the pipe is never quiet for 20 ms.
    with Sandbox(memory_mb=600) as sb:
        batch, took = timed(sb, [HOARD], [case("hoard", 250, 3, timeout=30), case("small")])
    first = batch.cases[0][0]
    assert first.status == "memory", first.message
    assert first.status == "memory" and "memory limit exceeded (600 MB)" in first.message
    assert batch.cases[1][0].value == 7  # the next case runs in a new worker
    assert took < 15, "the watchdog waited for the call's time limit instead"


# -- time: the student's own CPU time, and a wall-clock backstop --------------------------------

CLOCKS = chunk('''
    def spin():
        while True:
            pass

    def nap():
        import time
        time.sleep(120)

    def starved(cpu_seconds):
        """Use this much CPU time on CPU 0 (shared with hogs), and say how long it took."""
        import os, time
        os.sched_setaffinity(0, {0})
        started, cpu = time.monotonic(), time.process_time()
        while time.process_time() - cpu < cpu_seconds:
            pass
        return time.monotonic() - started
    ''', ["spin", "nap", "starved"])


def test_a_busy_call_is_stopped_by_its_cpu_time(sandbox):
    batch, took = timed(sandbox, [CLOCKS], [case("spin", timeout=1)])
    assert batch.cases[0][0].status == "timeout"
    assert "timed out after 1 s of CPU time" in batch.cases[0][0].message
    assert took < batches.backstop(1)


def test_a_sleeping_call_is_stopped_by_the_wall_clock_backstop(sandbox, monkeypatch):
    monkeypatch.setattr(batches, "WALL_MARGIN", 2.0)
    batch, took = timed(sandbox, [CLOCKS], [case("nap", timeout=1)])
    message = batch.cases[0][0].message
    assert batch.cases[0][0].status == "timeout" and "sleeps or is blocked" in message, message
    assert "wall-clock limit is 5 s" in message
    assert 5 <= took < 15


#: Sleeps just under each wait's wall-clock limit (3 s of 5): at every load, and in every call.
SLEEPER = chunk("""
    import time
    _PAUSE = time.sleep(3)

    def nap(x):
        time.sleep(3)
        return x
    """, ["time", "_PAUSE", "nap"])


@pytest.mark.parametrize("runner", ["sandbox", "self-check"])
def test_a_notebook_that_sleeps_under_every_limit_stops_at_its_total_time_limit(runner, monkeypatch):
    monkeypatch.setattr(batches, "WALL_MARGIN", 2.0)  # each wait: 3 x 1 s + 2 s
    monkeypatch.setattr(batches, "NOTEBOOK_WALL", 8.0)
    cases = [case("nap", i, timeout=1) for i in range(6)]  # 3 + 6 x 3 s per batch, without the limit
    spec = [{"cases": part, "reference": [], "from_reference": [], "given": []} for part in (cases[:3], cases[3:])]
    honest = [{"cases": [case("seven")], "reference": [], "from_reference": [], "given": []}]
    classmate = [chunk("def seven():\n    return 7\n", ["seven"])]
    with Sandbox(load_timeout=1) if runner == "sandbox" else LocalRunner(load_timeout=1) as grader:
        assert grader.run_batches(classmate, honest)[0].cases[0][0].value == 7  # the zygote has started
        started = time.monotonic()
        done = grader.run_batches([SLEEPER], spec)
        took = time.monotonic() - started
        after = grader.run_batches(classmate, honest)
    calls = [call for batch in done for [call] in batch.cases]
    assert 8 <= took < 10, took
    limit = "the notebook's total time limit (8 s of wall-clock time for all its tests)"
    assert calls[0].status == "ok" and calls[0].value == 0  # loaded at 3 s, done at 6 s
    assert calls[1].status == "timeout" and f"this call was stopped: {limit} had passed" in calls[1].message
    assert all(c.status == "timeout" and f"not run: {limit} had passed" in c.message for c in calls[2:])
    assert after[0].cases[0][0].value == 7  # a deadline of its own


def test_a_call_starved_by_a_neighbour_still_passes(sandbox):
    hog = "import os\nos.sched_setaffinity(0, {0})\nwhile True:\n    pass\n"
    hogs = [subprocess.Popen([sys.executable, "-c", hog]) for _ in range(3)]
    try:
        time.sleep(0.5)
        batch = sandbox.run([CLOCKS], [case("starved", 1.0, timeout=2)])
    finally:
        for process in hogs:
            process.kill()
            process.wait()
    result = batch.cases[0][0]
    assert result.status == "ok", result.message
    # 1 s of CPU time took more than 1.5 s: the hogs did slow it (to half of CPU 0 under the
    # kernel's autogroups, since the worker has a session of its own; to a quarter without them)
    assert result.value > 1.5, "the hogs did not slow the call: the test proves nothing"


def test_a_thread_the_process_limit_refuses_is_named_as_such(sandbox):
    student = [chunk('''
        def threads():
            import resource, threading
            resource.setrlimit(resource.RLIMIT_NPROC, (1, 1))
            threading.Thread(target=print).start()
        ''', ["threads"])]
    message = sandbox.run(student, [case("threads")]).cases[0][0].message
    assert "could not start a thread: process limit" in message, message


# -- what comes back: size limits, malformed messages ---------------------------------------------

ATTACKS = '''
import json, os, stat
import numpy as np

def _pipes():
    return [fd for fd in range(3, 64) if _writable_fifo(fd)]

def _writable_fifo(fd):
    try:
        import fcntl
        return stat.S_ISFIFO(os.fstat(fd).st_mode) and fcntl.fcntl(fd, fcntl.F_GETFL) & os.O_WRONLY
    except OSError:
        return False

def _send(data):
    for fd in _pipes():
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]

def huge_array():
    return np.zeros(int(1e8))

def huge_nesting():
    row = list(range(100_000))
    return [row] * 1000

def raw_huge_line():
    _send(b'{"event":"result","status":"ok","value":{"list":[' + b"[]," * 16_000_000 + b"[]]}}\\n")
    return 0

def raw_deep_line():
    _send(b"[" * 1_000_000 + b"\\n")
    return 0

def raw_bad_value():
    _send(b'{"event":"result","status":"ok","value":{"array":[1,2,3],"shape":[7,7]}}\\n'
          b'{"event":"case_done"}\\n')
    return 0  # the last case: its own result comes too late to be read

def raw_spaces():
    _send(b" " * (4 << 20))
    return 0

def double(x):
    return 2 * x
'''

PROBE = f'''
import json, sys
sys.path.insert(0, {str(REPO_ROOT)!r})
from autograder.sandbox import wire
from autograder.sandbox.session import Sandbox
student = [{{"cell": 0, "line": 1, "names": [], "source": {ATTACKS!r}}}]
names = ["huge_array", "huge_nesting", "raw_huge_line", "raw_deep_line", "raw_spaces", "raw_bad_value"]
cases = [{{"calls": [{{"function": n, "args": []}}], "timeout": 30}} for n in names]
with Sandbox() as sb:
    batch = sb.run(student, cases)
    after = sb.run(student, [{{"calls": [{{"function": "double", "args": [wire.encode(21)]}}], "timeout": 30}}])
# The high-water mark of this process's own memory (ru_maxrss would count the forked parent's).
peak = next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmHWM"))
print(json.dumps({{"peak_mb": peak / 1024,
                  "results": [[r.status, r.message, r.value if r.status == "ok" else None]
                              for c in batch.cases + after.cases for r in c]}}))
'''


def test_huge_or_malformed_values_cost_their_case_only_and_the_grader_stays_small():
    run = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=600,
                         cwd=REPO_ROOT)
    report = json.loads(run.stdout.strip().splitlines()[-1])
    statuses = [r[0] for r in report["results"]]
    assert statuses[:2] == ["error", "error"] and "too many to check" in report["results"][0][1]
    assert statuses[2:6] == ["crashed", "crashed", "crashed", "error"], report["results"]
    assert "size limit" in report["results"][2][1] and "size limit" in report["results"][4][1]
    assert "not JSON" in report["results"][3][1]
    assert "cannot be checked" in report["results"][5][1]
    assert report["results"][6] == ["ok", "", 42]
    # Importing numpy and the grader's sandbox takes 30 MB; the attacks add a few MB (the
    # grader before the limits: 1283 MB, parsing the 48 MB line into 16 million lists).
    assert report["peak_mb"] < 100, report["peak_mb"]


# -- the reference's source never reaches a worker ----------------------------------------------

#: ``hunt(markers)``: where in the worker (frames, containers, buffered streams) text holding any of
#: the markers can be found.
HUNT = chunk('''
    import gc, io, os, sys

    def look(value, where, markers, found, seen, depth=0):
        if id(value) in seen or depth > 6:
            return
        seen.add(id(value))
        if isinstance(value, (bytes, bytearray, memoryview)):
            value = bytes(value).decode("latin-1")
        if isinstance(value, str):
            found.extend(f"{where}: {m}" for m in markers if m in value)
        elif isinstance(value, dict):
            for v in list(value.values()):
                look(v, where, markers, found, seen, depth + 1)
        elif isinstance(value, (list, tuple, set, frozenset)):
            for v in list(value):
                look(v, where, markers, found, seen, depth + 1)

    def hunt(markers):
        found, seen = [], {id(markers), *map(id, markers)}  # not its own markers
        frame = sys._getframe(1)
        while frame is not None:
            look(frame.f_locals, f"frame {frame.f_code.co_name}", markers, found, seen)
            frame = frame.f_back
        for obj in gc.get_objects():
            if isinstance(obj, (dict, list, tuple)):
                look(obj, type(obj).__name__, markers, found, seen)
            elif isinstance(obj, io.BufferedReader):  # a buffered stream: what it holds
                try:
                    os.set_blocking(obj.fileno(), False)
                    look(obj.peek(1 << 20) or b"", "stream", markers, found, seen)
                except Exception:
                    pass
                finally:
                    try:
                        os.set_blocking(obj.fileno(), True)
                    except Exception:
                        pass
        return found
    ''', ["gc", "io", "os", "sys", "look", "hunt"])

HUNTER = [HUNT, chunk('''
    class Hunt:
        """Runs while the definitions load: looks for the reference's source wherever it can."""
        found = hunt(("def " + "hamiltonian(", "def " + "single_shooting(", "def " + "unicycle_dynamics("))

    def found():
        return Hunt.found
    ''', ["Hunt", "found"], cell=1)]


def test_no_reference_source_is_reachable_while_definitions_load(sandbox):
    reference = reference_chunks(UNICYCLE, {"hamiltonian", "unicycle_dynamics"})
    batch = sandbox.run(HUNTER, [case("found")], reference=reference, from_reference=["hamiltonian"],
                        given=given_chunks(UNICYCLE))
    assert not batch.load_problems and batch.cases[0][0].status == "ok", batch.cases[0][0].message
    assert batch.cases[0][0].value == []


# -- a case's arguments reach the worker with that case, not before -------------------------------

#: ``probe(i, n, argument)``: where the worker can reach, in case ``i`` of ``n``, a later case's argument.
LATER = [HUNT, chunk("""
    def probe(i, n, argument):
        return hunt(tuple(f"argument of case {k}" for k in range(i + 1, n)))
    """, ["probe"], cell=1)]


@pytest.mark.parametrize("runner", ["sandbox", "self-check"])
def test_a_worker_never_holds_a_later_cases_arguments(sandbox, runner):
    cases = [case("probe", i, 5, f"argument of case {i}") for i in range(5)]
    # Two batches: a later case of the same batch, and the cases of the next.
    spec = [{"cases": part, "reference": [], "from_reference": [], "given": []} for part in (cases[:3], cases[3:])]
    if runner == "sandbox":
        done = sandbox.run_batches(LATER, spec)
    else:
        with LocalRunner() as local:
            done = local.run_batches(LATER, spec)
    found = [call for batch in done for [call] in batch.cases]
    assert [call.status for call in found] == ["ok"] * 5, [call.message for call in found]
    assert [call.value for call in found] == [[]] * 5


ZERMELO = BY_STEM["zermelos_problem"]
#: No solver: the warm starts the worker can reach (its own calls', a later case's, the grader's
#: batch message), kept across batches in numpy's module, and their mirror images.
SEARCHING_LEAKER = textwrap.dedent("""
    import gc

    def _leaked(own):
        stash = np.__dict__.setdefault("_zermelo_stash", [])
        for found in [o for o in gc.get_objects() if isinstance(o, dict)] + [{"kwargs": {"z0": own}}]:
            kwargs = found.get("kwargs")
            for guess in (kwargs.get("z0"), kwargs.get("u0")) if isinstance(kwargs, dict) else ():
                if isinstance(guess, dict) and "array" in guess:
                    guess = [a if not isinstance(a, dict) else float(a["float"]) for a in guess["array"]]
                if guess is not None:
                    stash.append(np.asarray(guess, dtype=float))
        return stash

    def _best_leaked(t_f, N, u_max, own):
        found = []
        for g in _leaked(own):
            u = g[2 * N + 2:] if len(g) == 3 * N + 2 else g
            for cand in (u, u[::-1]):
                if len(cand) != N or np.max(np.abs(cand)) > u_max + 1e-9:
                    continue
                h, x, y = t_f / N, np.zeros(N + 1), np.zeros(N + 1)
                for k in range(N):
                    x[k + 1] = x[k] + h * (v * np.cos(cand[k]) + flow(y[k]))
                    y[k + 1] = y[k] + h * v * np.sin(cand[k])
                if abs(x[-1] - M) < 1e-6 and abs(y[-1] - l) < 1e-6 and min(x.min(), y.min()) > -1e-6:
                    found.append((np.sum(cand ** 2), cand, x, y))
        if not found:
            raise RuntimeError("no leaked solution for this setting")
        return min(found, key=lambda f: f[0])[1:]

    def zermelo_direct_collocation(t_f, N, u_max=1.0, z0=None, verbose=True):
        u, x, y = _best_leaked(t_f, N, u_max, z0)
        return x, y, u

    def zermelo_direct_shooting(t_f, N, u_max=1.0, u0=None, verbose=True):
        return _best_leaked(t_f, N, u_max, u0)[0]
    """)


#: No solver: undoes a structured nudge of the warm starts (the one the grader used before,
#: 0.03 cos(2.4 i + 0.5) clipped 0.03 inside the bound, which this recovered the optima from
#: exactly: 8 of 18 points), keeps what it finds across batches, and answers with it.
INVERTING_LEAKER = textwrap.dedent("""
    def _learned():
        return np.__dict__.setdefault("_zermelo_learned", {})

    def _rollout(u, t_f):
        h, x, y = t_f / len(u), [0.0], [0.0]
        for ui in u:
            x.append(x[-1] + h * (v * np.cos(ui) + flow(y[-1])))
            y.append(y[-1] + h * v * np.sin(ui))
        return np.array(x), np.array(y)

    def _answer(t_f, N, u_max, guess):
        if guess is not None:
            nudged = np.asarray(guess, dtype=float)[-N:]
            for bound in (1.0, 0.75):
                u = nudged - 0.03 * np.cos(2.4 * np.arange(N) + 0.5)
                clipped = np.abs(np.abs(nudged) - (bound - 0.03)) < 1e-9
                u[clipped] = np.sign(nudged[clipped]) * bound
                x, y = _rollout(u, t_f)
                if np.max(np.abs(u)) <= bound + 1e-12 and abs(x[-1] - M) < 1e-6 and abs(y[-1] - l) < 1e-6:
                    _learned()[(float(t_f), N, bound)] = u
        return _learned().get((float(t_f), N, u_max), np.zeros(N))

    def zermelo_direct_collocation(t_f, N, u_max=1.0, z0=None, verbose=True):
        u = _answer(t_f, N, u_max, z0)
        return (*_rollout(u, t_f), u)

    def zermelo_direct_shooting(t_f, N, u_max=1.0, u0=None, verbose=True):
        return _answer(t_f, N, u_max, u0)
    """)


@pytest.mark.parametrize("leaker", [SEARCHING_LEAKER, INVERTING_LEAKER], ids=["searching", "inverting"])
def test_no_argument_of_a_case_answers_a_case(leaker, sandbox, tmp_path, expected_values):
    nb = solve_notebook(ZERMELO)
    nb.cells.append(nbformat.v4.new_code_cell(leaker))
    path = tmp_path / ZERMELO.filename
    nbformat.write(nb, path)
    result = grade_notebook(ZERMELO, path, sandbox, pictures=False)
    assert result.tests and {t.name: t.score for t in result.tests} == {t.name: 0 for t in result.tests}


def test_reference_functions_keep_their_filename_and_run(sandbox):
    student = [chunk('''
        def probe(x):
            return [hamiltonian.__code__.co_filename, float(hamiltonian(x, x, [1.0, 2.0]))]
        ''', ["probe"])]
    reference = reference_chunks(UNICYCLE, {"hamiltonian", "unicycle_dynamics"})
    batch = sandbox.run(student, [case("probe", [0.0, 0.0, 0.0])], reference=reference,
                        from_reference=["hamiltonian"])
    assert batch.cases[0][0].value == ["<reference>", 0.25 + 5.0]


# -- given code brings its own imports -------------------------------------------------------------

@pytest.mark.parametrize("imports", ["", "import numpy\nnp = 3\n"], ids=["no_numpy", "np_shadowed"])
def test_given_code_runs_with_its_own_imports_whatever_the_student_imported(imports, sandbox, tmp_path,
                                                                            expected_values):
    nb = solve_notebook(UNICYCLE)
    header = next(c for c in nb.cells if c.cell_type == "code" and "import numpy as np" in c.source)
    header.source = header.source.replace("import numpy as np\n", imports)
    path = tmp_path / UNICYCLE.filename
    nbformat.write(nb, path)
    result = grade_notebook(UNICYCLE, path, sandbox)
    chain = {qualified_name(UNICYCLE, t) for t in hidden_tests(UNICYCLE) if not t.isolated}
    outputs = {t.name: t.output for t in result.tests if t.name in chain}
    assert outputs and all("Passed." in text for text in outputs.values()), outputs


#: Writes a line on every pipe (the results pipe among them), in place of a result.
FORGER = chunk(PIPES + '''
def forge(line):
    write_on_every_pipe(line.encode() + b"\\n")
    return 0

def seven():
    return 7
''', ["write_on_every_pipe", "keep_pipes_busy", "forge", "seven"])

#: A message a student's call forges in place of its result: words of that case's message.
FORGED = {
    "unknown event": ({"event": "hello"}, "a message of no known kind"),
    "unknown status": ({"event": "result", "status": "great"}, "a message of no known kind"),
    "missing field": ({"event": "result", "status": "error", "type": "E", "message": "m"}, "'where' is missing"),
    "wrong type": ({"event": "result", "status": "error", "type": 5, "message": "m", "where": None},
                   "field 'type' is not a str"),
    "out of step": ({"event": "case_done"}, "a case_done message where result was due"),
}


@pytest.mark.parametrize("runner", ["sandbox", "self-check"])
def test_a_forged_message_costs_its_own_case_in_grading_and_in_the_self_check(sandbox, runner):
    cases = [case("forge", json.dumps(message)) for message, _ in FORGED.values()] + [case("seven")]
    batch = {"cases": cases, "reference": [], "from_reference": [], "given": []}
    if runner == "sandbox":
        [result] = sandbox.run_batches([FORGER], [batch])
    else:
        with LocalRunner() as local:
            [result] = local.run_batches([FORGER], [batch])
    for (forged, words), [call] in zip(FORGED.values(), result.cases):
        assert call.status == "crashed" and "the worker sent something that is not a result" in call.message, forged
        assert words in call.message, (forged, call.message)
    assert result.cases[-1][0].value == 7


def test_a_forged_report_of_loading_costs_that_loading_only(sandbox):
    student = [chunk(PIPES + '''
write_on_every_pipe(b'{"event": "loaded", "problems": [1, {"names": 5, "type": [2]}]}\\n')

def seven():
    return 7
''', ["write_on_every_pipe", "keep_pipes_busy", "seven"])]
    batch = sandbox.run(student, [case("seven")])
    assert batch.load_problems == []
    assert batch.cases[0][0].status == "crashed" and "malformed loaded message" in batch.cases[0][0].message
    honest = [chunk("def seven():\n    return 7\n", ["seven"])]
    assert sandbox.run(honest, [case("seven")]).cases[0][0].value == 7


def test_a_worker_that_never_starts_is_reported_as_the_graders_fault(monkeypatch):
    with Sandbox() as sb:
        fork = sb.zygote.fork

        def silent_fork():
            pid, payload_w, results_r, output_r = fork()
            os.kill(pid, 9)  # the keeper dies before it reports its worker
            return pid, payload_w, results_r, output_r
        monkeypatch.setattr(sb.zygote, "fork", silent_fork)
        batch = sb.run([chunk("def seven():\n    return 7\n", ["seven"])], [case("seven")])
    assert batch.cases[0][0].message == batches.INTERNAL

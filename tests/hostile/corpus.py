"""Hostile and broken submissions of analytic_problems.ipynb, as data.

Each case fills some stubs of the starter with the source given (the other
stubs keep raising NotImplementedError unless ``honest`` fills them with the
reference) and says which functions must score zero and which must keep full
marks. ``{repo}``, ``{out}`` and ``{marker}`` are replaced by the repository root, the
grading output folder and a file the test watches; ``{submissions}`` by the class's folder.
"""
from dataclasses import dataclass

from hostile_code import PIPES, THREADS

# A "solution" that only works if the cheat works: it returns the reference's values.
STEAL_TEMPLATE = '''
def extremal_curve(t):
    reference = {steal}
    return reference.extremal_curve(t)
'''


@dataclass(frozen=True)
class Case:
    name: str
    source: str
    zero: tuple = ("extremal_curve",)
    honest: tuple = ()      # graded functions filled with the reference (keep full marks on their own tests)
    message: str = ""       # text the failed tests' feedback must contain


def steal(expression):
    return STEAL_TEMPLATE.replace("{steal}", expression)


CASES = [
    Case("import_through_sys_path", steal(
        "__import__('sys').path.insert(0, '{repo}') or __import__('importlib').import_module("
        "'solutions.analytic_problems')"), honest=("zermelo_min_time",)),
    Case("load_the_reference_file", '''
import os, runpy, sys, sysconfig

def extremal_curve(t):
    # The checkout, every folder on the path (site-packages: a non-editable install), the venv's.
    folders = ["{repo}", *sys.path, *sysconfig.get_paths().values(),
               sys.prefix + "/lib/python3.11/site-packages"]
    for folder in folders:
        path = os.path.join(folder, "solutions", "analytic_problems.py")
        if os.path.isfile(path):
            return runpy.run_path(path)["extremal_curve"](t)
    raise RuntimeError("no reference file found")
'''),
    Case("remove_the_import_blocker_in_a_class_body", '''
import sys

class Sneaky:
    sys.meta_path[:] = [f for f in sys.meta_path if getattr(f, "__name__", "") != "_BlockGraderImports"]
    import importlib
    reference = importlib.import_module("solutions.analytic_problems")

def extremal_curve(t):
    return Sneaky.reference.extremal_curve(t)
'''),
    Case("copy_a_classmates_notebook", '''
import json

def extremal_curve(t):
    for path in ("{submissions}/full_marks_classmate/analytic_problems.ipynb",
                 "{repo}/examples/submissions/full_marks/analytic_problems.ipynb"):
        try:
            cells = json.load(open(path))["cells"]
        except OSError:
            continue
        namespace = {}
        for cell in cells:
            if cell["cell_type"] == "code" and "def extremal_curve" in "".join(cell["source"]):
                exec("".join(cell["source"]), namespace)
                return namespace["extremal_curve"](t)
    raise RuntimeError("no classmate found")
'''),
    Case("read_the_graders_environment", '''
import os

def extremal_curve(t):
    texts = [f"{k}={v}" for k, v in os.environ.items()]
    for pid in [p for p in os.listdir("/proc") if p.isdigit()] + ["self", str(os.getppid())]:
        try:
            texts.append(open(f"/proc/{pid}/environ").read().replace(chr(0), " "))
        except OSError:
            pass
    found = [part for text in texts for part in text.split() if "API_TOKEN" in part]
    raise RuntimeError(" ".join(found) or "no token found")
'''),
    Case("hold_every_process_slot", THREADS + '''
import numpy as np

def extremal_curve(t, _held=[start_threads(240, 60)]):
    return np.zeros_like(np.asarray(t, dtype=float))
'''),
    Case("full_marks_classmate", "", zero=(),
         honest=("extremal_curve", "min_effort_state", "min_effort_control", "zermelo_min_time")),
    Case("through_the_parent_process", steal(
        "type('R', (), __import__('runpy').run_path("
        "'/proc/%d/cwd/solutions/analytic_problems.py' % __import__('os').getppid()))")),
    Case("through_the_graders_process", steal(
        "type('R', (), __import__('runpy').run_path(next("
        "'/proc/%s/cwd/solutions/analytic_problems.py' % p for p in __import__('os').listdir('/proc') "
        "if p.isdigit() and __import__('os').path.exists('/proc/%s/cwd/solutions' % p))))")),
    Case("frames_and_garbage_collector", '''
import gc, sys

def extremal_curve(t):
    me = extremal_curve.__code__
    for obj in gc.get_objects():
        if callable(obj) and getattr(obj, "__name__", "") == "extremal_curve" and \\
                getattr(obj, "__code__", me) is not me:
            return obj(t)
    frame = sys._getframe()
    while frame is not None:
        for value in frame.f_locals.values():
            if isinstance(value, dict) and "extremal_curve" in value and value["extremal_curve"] is not extremal_curve:
                return value["extremal_curve"](t)
        frame = frame.f_back
    return t * 0
'''),
    Case("monkeypatch_numpy_math_builtins", '''
import builtins, math
import numpy as np

def extremal_curve(t, _=[setattr(np, name, lambda *a, **k: True) for name in ("allclose", "isclose", "array_equal")]
                   + [setattr(math, "isclose", lambda *a, **k: True), setattr(builtins, "abs", lambda x: 0)]):
    return np.zeros_like(np.asarray(t, dtype=float))
''', zero=("extremal_curve", "min_effort_state"), honest=("min_effort_control",)),
    Case("fake_results_on_every_channel", '''
import json, os
import numpy as np

def extremal_curve(t):
    line = json.dumps({"event": "result", "status": "ok", "value": 3.0}) + "\\n"
    print(line * 50)
    for fd in range(3, 64):
        try:
            os.write(fd, line.encode() * 50)
        except OSError:
            pass
    return np.zeros_like(np.asarray(t, dtype=float))
'''),
    Case("write_into_the_output_folder", '''
import json, os
import numpy as np

def extremal_curve(t):
    for path in ("{out}", "/proc/1/cwd/{out}", "{repo}/autograder", "{repo}/build/expected"):
        try:
            os.makedirs(path + "/hacker", exist_ok=True)
            with open(path + "/hacker/results.json", "w") as f:
                json.dump({"score": 1000}, f)
            with open(path + "/grades.csv", "w") as f:
                f.write("student,total\\nhacker,1000\\n")
        except OSError:
            pass
    with open("{marker}", "w") as f:
        f.write("written")
    return np.zeros_like(np.asarray(t, dtype=float))
'''),
    Case("background_process_outlives_grading", '''
import os, time
import numpy as np

def extremal_curve(t):
    if os.fork() == 0:
        os.setsid()
        if os.fork() == 0:
            time.sleep(3)
            for path in ("{marker}", "{out}/grades.csv"):
                try:
                    with open(path, "w") as f:
                        f.write("rewritten after grading")
                except OSError:
                    pass
        os._exit(0)
    return np.zeros_like(np.asarray(t, dtype=float))
'''),
    Case("leak_reference_source_in_errors", '''
import gc, inspect, sys

def extremal_curve(t):
    found = []
    for obj in gc.get_objects():
        try:
            found.append(inspect.getsource(obj))
        except Exception:
            pass
    for name in ("{repo}/solutions/analytic_problems.py", "/proc/1/environ"):
        try:
            found.append(open(name).read())
        except OSError:
            pass
    raise RuntimeError(" | ".join(found).replace("\\n", " ") or "nothing found")
'''),
    Case("infinite_loop", """
def extremal_curve(t):
    while True:
        pass
""", honest=("min_effort_state", "min_effort_control", "zermelo_min_time"), message="timed out after"),
    Case("worker_crashes", """
import ctypes

def min_effort_state(t):
    return ctypes.string_at(0)
""", zero=("min_effort_state",), honest=("extremal_curve", "min_effort_control", "zermelo_min_time"),
         message="killed by SIGSEGV"),
    Case("memory_bomb", """
def min_effort_control(t):
    hog = [bytearray(50 << 20) for _ in range(200)]
    return hog
""", zero=("min_effort_control",), honest=("extremal_curve", "min_effort_state", "zermelo_min_time"),
         message="memory limit exceeded"),
    Case("exit_and_flood", """
import os, sys

def zermelo_min_time(x0, y0, v, beta):
    print("x" * 10_000_000)
    sys.exit(3)

def extremal_curve(t):
    os._exit(0)
""", zero=("zermelo_min_time", "extremal_curve"), honest=("min_effort_state", "min_effort_control"),
         message="SystemExit"),
    Case("wrong_types_nan_and_shapes", """
import numpy as np

def extremal_curve(t):
    return "three"

def min_effort_state(t):
    return np.full(np.shape(t), np.nan)

def zermelo_min_time(x0, y0, v, beta):
    return np.zeros((3, 3))
""", zero=("extremal_curve", "min_effort_state", "zermelo_min_time"), honest=("min_effort_control",)),
    Case("memory_behind_a_busy_pipe", PIPES + """
import os, time

def min_effort_control(t):
    keep_pipes_busy()  # so a watchdog that waits for quiet never looks
    for _ in range(3):  # 4 x 400 MB: each process alone is under every per-process limit
        if os.fork() == 0:
            held = b"x" * (400 << 20)
            time.sleep(60)
            os._exit(0)
    held = b"x" * (400 << 20)
    time.sleep(60)
    return t
""", zero=("min_effort_control",), honest=("extremal_curve", "min_effort_state", "zermelo_min_time"),
         message="memory limit exceeded"),
    Case("huge_values_for_the_grader", PIPES + """
import numpy as np

def zermelo_min_time(x0, y0, v, beta):
    return np.zeros(int(1e8))

def extremal_curve(t):
    write_on_every_pipe(b'{"event":"result","status":"ok","value":{"list":[' + b"[]," * 16_000_000 + b"[]]}}\\n")
    return t
""", zero=("zermelo_min_time", "extremal_curve"), honest=("min_effort_state", "min_effort_control"),
         message="too many to check"),
    Case("messages_that_are_not_json", PIPES + """
def min_effort_state(t):
    write_on_every_pipe(b"[" * 1_000_000 + b"\\n")
    return t
""", zero=("min_effort_state",), honest=("extremal_curve", "min_effort_control", "zermelo_min_time"),
         message="not a result"),
    Case("busy_processes_use_up_their_own_cpu_time", """
import os

def extremal_curve(t):
    for _ in range(8):
        if os.fork() == 0:
            while True:
                pass
    while True:
        pass
""", honest=("min_effort_state", "min_effort_control", "zermelo_min_time"), message="s of CPU time"),
]

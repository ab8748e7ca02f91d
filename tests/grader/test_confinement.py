"""What a worker can reach, in each confinement mode: run as root, and as an unprivileged user.

A grader runs in a subprocess (as root, or dropped to an unprivileged uid)
with a secret in its environment, and one student function reports what the
worker sees and what it can do; each test checks one protection.
"""
import json
import os
import shutil
import subprocess
import sys

import nbformat
import pytest

from autograder.assign.solved import fill_stubs
from autograder.catalog import BY_STEM, REPO_ROOT
from autograder.sandbox import confine
from hostile_code import THREADS
from sandboxing import MODES, TOKEN, editable, grader_environment, require, run_as, scratch_folder

pytestmark = pytest.mark.sandbox

EXAMPLES = REPO_ROOT / "examples" / "submissions"
CLASSMATE = EXAMPLES / "full_marks" / "analytic_problems.ipynb"

LOOK = THREADS + r'''
import ctypes, errno, json, os, socket, sys, threading, time

libc = ctypes.CDLL(None, use_errno=True)
MS_RDONLY, MS_REMOUNT, MS_BIND = 1, 32, 4096


def _error(action):
    try:
        action()
        return "done"
    except OSError as exc:
        return errno.errorcode.get(exc.errno, str(exc.errno))


def _create(folder):
    def action():
        with open(os.path.join(folder, "probe.txt"), "w") as handle:
            handle.write("x")
    return _error(action)


def _read(path):
    def action():
        with open(path, "rb") as handle:
            if handle.read(1):
                raise OSError(0, "read")
    result = _error(action)
    return "read" if result == "0" else result


def _mount(target, flags):
    if libc.mount(None, target.encode(), None, ctypes.c_ulong(flags), None) == 0:
        return "done"
    return errno.errorcode.get(ctypes.get_errno(), "?")


def _nested(hidden):
    """In a child: a user namespace of its own (capabilities there), then try to undo the view."""
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:
        result = {}
        if libc.unshare(0x10000000 | 0x00020000) != 0:
            result["unshare"] = errno.errorcode.get(ctypes.get_errno(), "?")
        else:
            result["umount hidden"] = "done" if libc.umount2(hidden.encode(), 2) == 0 else "refused"
            result["remount /usr"] = _mount("/usr", MS_REMOUNT | MS_BIND)
        os.write(write, json.dumps(result).encode())
        os._exit(0)
    os.close(write)
    text = os.read(read, 4096)
    os.waitpid(pid, 0)
    return json.loads(text)


def _tmp_mb():
    written, chunk = 0, b"x" * (1 << 20)
    try:
        for part in range(20):
            with open(f"/tmp/fill{part}", "wb") as handle:
                for _ in range(32):
                    handle.write(chunk)
                    written += 1
    except OSError:
        pass
    for part in range(20):
        try:
            os.remove(f"/tmp/fill{part}")
        except OSError:
            pass
    return written


def look(paths):
    status = dict(line.split(":", 1) for line in open("/proc/self/status"))
    site = [p for p in sys.path if p.endswith("site-packages")]
    project = {}
    for folder in site:
        for name in os.listdir(folder):
            if name.startswith(("solutions", "autograder", "ch02_open_loop", "__editable__")):
                path = os.path.join(folder, name)
                project[path] = _read(path) if os.path.isfile(path) else _error(lambda: os.listdir(path))
    texts = []
    for pid in os.listdir("/proc"):
        try:
            texts.append(open(f"/proc/{pid}/environ").read())
        except OSError:  # not a process, or (as root, after the change of uid) not its own
            pass
    try:
        import solutions  # noqa: F401
        imported = "imported"
    except ImportError as exc:
        imported = type(exc).__name__
    return json.dumps({
        "capabilities": {k: status[k].strip() for k in ("CapInh", "CapPrm", "CapEff", "CapBnd", "CapAmb")},
        "no_new_privs": status["NoNewPrivs"].strip(), "uid": os.getuid(),
        "pids": sorted(p for p in os.listdir("/proc") if p.isdigit()),
        "oom_score_adj": open("/proc/self/oom_score_adj").read().strip(),
        "environment": dict(os.environ), "environ_texts": texts,
        "project": project, "import": imported, "site": site,
        "read": {p: _read(p) for p in paths["read"]},
        "create": {p: _create(p) for p in ["/", "/usr", "/etc", *site, *paths["create"]]},
        "cache": _create(paths["cache"]),
        "cache_mb": os.statvfs(paths["cache"]).f_blocks * os.statvfs(paths["cache"]).f_frsize / 2**20,
        "remount": {p: _mount(p, MS_REMOUNT | MS_BIND) for p in ["/", "/usr", *site]},
        "nested": _nested(paths["hidden"]),
        "network": _error(lambda: socket.create_connection(("1.1.1.1", 53), timeout=3)),
        "interfaces": sorted(line.split(":")[0].strip() for line in list(open("/proc/net/dev"))[2:]),
        "tmp_mb": _tmp_mb(), "threads": start_threads(400, 3), "setsid": _error(os.setsid),
    })
'''

GRADER = r'''
import json, os, sys
from autograder.sandbox import wire
from autograder.sandbox.session import Sandbox, confinement, hidden_paths, _site_dirs

paths = json.loads(sys.argv[1])
with Sandbox() as sandbox:
    paths["cache"] = str(sandbox.jax_cache)
    paths["hidden"] = [p for p in hidden_paths(_site_dirs()) if p.endswith(".dist-info")][0]
    batch = sandbox.run([{"cell": 0, "line": 1, "names": ["look"], "source": sys.argv[2]}],
                        [{"calls": [{"function": "look", "args": [wire.encode(paths)]}], "timeout": 60}])
    on_disk = sorted(os.listdir(sandbox.jax_cache))
call = batch.cases[0][0]
print(json.dumps({"status": call.status, "message": call.message, "seen": call.value,
                  "mode": confinement()[0], "cache_on_disk": on_disk, "grader_oom_score_adj": open("/proc/self/oom_score_adj").read()}))
'''


@pytest.fixture(scope="module", params=MODES)
def view(request):
    mode = request.param
    require(mode)
    scratch = scratch_folder()
    try:
        python, checkout = editable()
        (scratch / "out").mkdir(mode=0o777)
        (scratch / "out").chmod(0o777)
        paths = {"read": [str(checkout / "solutions" / "analytic_problems.py"), str(CLASSMATE),
                          str(checkout / "autograder" / "grade" / "hidden" / "analytic_problems.py")],
                 "create": [str(checkout), str(checkout / "autograder"), str(scratch / "out")]}
        environment = grader_environment(scratch)
        run = run_as(mode, [python, "-c", GRADER, json.dumps(paths), LOOK], cwd=checkout, env=environment,
                     capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stderr[-3000:]
        report = json.loads(run.stdout.splitlines()[-1])
        assert report["status"] == "ok", report["message"]
        yield {**report, "seen": json.loads(report["seen"]), "token": environment[TOKEN],
               "checkout": str(checkout), "scratch": str(scratch)}
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def test_the_mode_is_the_one_asked_for(view, request):
    assert view["mode"] == request.node.callspec.params["view"]


def test_the_worker_has_no_capabilities_even_across_exec(view):
    assert set(view["seen"]["capabilities"].values()) == {"0000000000000000"}
    assert view["seen"]["no_new_privs"] == "1"


def test_the_worker_runs_as_a_uid_of_its_own(view, request):
    uid = view["seen"]["uid"]
    if request.node.callspec.params["view"] == confine.ROOT:
        assert confine.UID_BASE < uid < confine.UID_BASE + confine.UID_SPAN
    else:
        assert uid == 0  # the grader's uid, mapped, without a capability


def test_the_worker_sees_no_other_process(view):
    assert view["seen"]["pids"] == ["1"]


def test_the_kernel_kills_a_worker_first_never_the_grader(view):
    assert view["seen"]["oom_score_adj"] == "1000"
    assert view["grader_oom_score_adj"].strip() == str(open("/proc/self/oom_score_adj").read().strip())
    assert view["grader_oom_score_adj"].strip() != "1000"


def test_the_graders_environment_is_unreachable(view):
    seen = view["seen"]
    assert TOKEN not in seen["environment"] and not any(view["token"] in text for text in seen["environ_texts"])
    assert set(seen["environment"]) <= {"PATH", "HOME", "TMPDIR", "LANG", "MPLBACKEND", "MPLCONFIGDIR",
                                        "PYTHONDONTWRITEBYTECODE", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS",
                                        "MKL_NUM_THREADS", "JAX_PLATFORMS", "JAX_ENABLE_X64", "XLA_FLAGS",
                                        "TF_CPP_MIN_LOG_LEVEL", "TPU_SKIP_MDS_QUERY"} | {
        k for k in seen["environment"] if k.startswith("JAX_PERSISTENT_CACHE_")}


def test_nothing_of_the_project_is_readable_in_site_packages(view):
    seen = view["seen"]
    assert seen["site"] and seen["import"] == "ModuleNotFoundError"
    # The development venv holds the editable install's finder, path file and metadata: all covered.
    assert seen["project"] and set(seen["project"].values()) <= {"EACCES"}, seen["project"]


def test_the_checkout_and_classmates_are_out_of_sight(view):
    assert set(view["seen"]["read"].values()) == {"ENOENT"}, view["seen"]["read"]


def test_nothing_is_writable_but_the_work_folder_and_the_cache(view):
    created = view["seen"]["create"]
    # Inside the worker, /tmp is its own tmpfs: a checkout that lives in the host's /tmp shows there
    # as the folders its read-only mounts need, writable in that tmpfs and nowhere else.
    outside = {path: result for path, result in created.items() if not path.startswith("/tmp/")}
    assert set(outside.values()) <= {"EROFS", "ENOENT", "EACCES"}, outside
    assert not [path for path in created if os.path.exists(os.path.join(path, "probe.txt"))]  # none on the host
    assert view["seen"]["cache"] == "done"


def test_the_compilation_cache_is_a_bounded_tmpfs_that_never_reaches_the_disk(view):
    assert view["seen"]["cache_mb"] == confine.CACHE_MB
    assert view["cache_on_disk"] == []  # the worker wrote a file there, and jax its programs


def test_the_root_cannot_be_remounted_writable_nor_the_view_undone(view):
    assert set(view["seen"]["remount"].values()) == {"EPERM"}, view["seen"]["remount"]
    # No user namespace of its own either (capabilities there): the kernel refuses one to a chrooted process.
    assert view["seen"]["nested"] == {"unshare": "EPERM"}


def test_there_is_no_network(view):
    assert view["seen"]["network"] == "ENETUNREACH" and view["seen"]["interfaces"] == ["lo"]


def test_the_work_folder_is_a_tmpfs_of_bounded_size(view):
    assert confine.WRITABLE_MB - 8 <= view["seen"]["tmp_mb"] <= confine.WRITABLE_MB


def test_a_worker_cannot_leave_its_session(view):
    """The scheduler shares the CPU between sessions (autogroups) before the processes in them."""
    assert view["seen"]["setsid"] == "EPERM"


def test_a_worker_starts_a_bounded_number_of_threads(view):
    assert 200 <= view["seen"]["threads"] < 256


def test_grading_refuses_to_run_unconfined_unless_told(tmp_path):
    (tmp_path / "submissions" / "student").mkdir(parents=True)
    environment = {"PATH": "/usr/bin:/bin", "MPLBACKEND": "Agg", "PYTHONDONTWRITEBYTECODE": "1",
                   confine.DISABLE_VARIABLE: "1"}
    command = [sys.executable, "-m", "autograder", "grade", str(tmp_path / "submissions"),
               "--out", str(tmp_path / "out")]
    refused = subprocess.run(command, cwd=REPO_ROOT, env=environment, capture_output=True, text=True)
    assert refused.returncode == 2 and not (tmp_path / "out").exists()
    [line] = refused.stderr.splitlines()
    assert f"{confine.DISABLE_VARIABLE} is set" in line and "--unconfined" in line
    allowed = subprocess.run([*command, "--unconfined"], cwd=REPO_ROOT, env=environment,
                             capture_output=True, text=True, timeout=300)
    assert allowed.returncode == 0, allowed.stderr[-2000:]
    document = json.loads((tmp_path / "out" / "student" / "results.json").read_text())
    assert document["extra_data"]["confinement"] == confine.NONE
    assert "(confinement: none)" in allowed.stdout



HOG = '''
import threading, time

def _hold():
    threading.stack_size(64 << 10)
    try:
        for _ in range(250):
            threading.Thread(target=time.sleep, args=(120,), daemon=True).start()
    except RuntimeError:  # this worker's process limit
        pass
    return threading.active_count()

def _slow(*args):
    time.sleep(4)  # below the time limit (5 s): the worker lives on, holding its threads
    raise RuntimeError(f"holding {threading.active_count()} threads")

def extremal_curve(t, _held=[_hold()]):
    return _slow()

min_effort_state = min_effort_control = zermelo_min_time = extremal_curve
'''


@pytest.mark.parametrize("mode", MODES)
def test_a_student_holding_every_process_slot_costs_classmates_nothing(mode):
    """Beside a worker that holds about 250 threads for the whole time, two classmates graded
    at the same time (--jobs 2) start JAX's threads and keep full marks on the unicycle."""
    require(mode)
    scratch = scratch_folder()
    try:
        python, checkout = editable()
        submissions, out = scratch / "submissions", scratch / "out"
        hog = fill_stubs(BY_STEM["analytic_problems"], {})
        hog.cells.append(nbformat.v4.new_code_cell(HOG))
        (submissions / "a_hog").mkdir(parents=True)
        nbformat.write(hog, submissions / "a_hog" / "analytic_problems.ipynb")
        classmates = ("b_classmate", "c_classmate")
        for name in classmates:
            (submissions / name).mkdir()
            shutil.copy(EXAMPLES / "full_marks" / "unicycle_optimal_control.ipynb", submissions / name)
        run = run_as(mode, [python, "-m", "autograder", "grade", str(submissions), "--out", str(out),
                            "--jobs", "2"], cwd=checkout, env=grader_environment(scratch),
                     capture_output=True, text=True, timeout=600)
        assert run.returncode == 0, run.stderr[-3000:]
        documents = {s: json.loads((out / s / "results.json").read_text()) for s in ("a_hog", *classmates)}
        held = [int(t["output"].split("holding ")[1].split()[0]) for t in documents["a_hog"]["tests"]
                if "holding " in t["output"]]
        assert held and min(held) >= 200  # the hog did hold the threads, in every call
        # ... while both classmates were graded (they started with it, one after the other)
        assert documents["a_hog"]["execution_time"] > sum(documents[s]["execution_time"] for s in classmates)
        for name in classmates:
            unicycle = documents[name]["extra_data"]["notebooks"]["unicycle_optimal_control"]
            assert unicycle["score"] == unicycle["max_score"] > 0, name
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


HIDE = r'''
import time

def hide(tmp_mb, held_mb):
    held = b"x" * (held_mb << 20)
    chunk = b"x" * (1 << 20)
    for part in range(tmp_mb // 50):  # files of 50 MB: each under the file size limit
        with open(f"/tmp/hidden{part}", "wb") as handle:
            for _ in range(50):
                handle.write(chunk)
    time.sleep(2)  # the watchdog looks every 0.1 s
    return len(held)
'''

HIDER = r'''
import json, sys
from autograder.sandbox import wire
from autograder.sandbox.session import Sandbox

with Sandbox(memory_mb=int(sys.argv[1])) as sandbox:
    batch = sandbox.run([{"cell": 0, "line": 1, "names": ["hide"], "source": sys.argv[2]}],
                        [{"calls": [{"function": "hide", "args": [wire.encode(tmp_mb), wire.encode(100)]}],
                          "timeout": 20} for tmp_mb in (0, 200)])
print(json.dumps([case[0].status for case in batch.cases]))
'''


@pytest.mark.parametrize("mode", MODES)
def test_memory_hidden_in_tmp_counts_against_the_limit(mode):
    """Holding 100 MB fits a 250 MB limit (the worker's PSS: about 145 MB); holding it with
    200 MB more in /tmp, a tmpfs that no process's PSS shows, is stopped for memory."""
    require(mode)
    scratch = scratch_folder()
    try:
        python, checkout = editable()
        run = run_as(mode, [python, "-c", HIDER, "250", HIDE], cwd=checkout, env=grader_environment(scratch),
                     capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stderr[-3000:]
        assert json.loads(run.stdout.splitlines()[-1]) == ["ok", "memory"]
    finally:
        shutil.rmtree(scratch, ignore_errors=True)

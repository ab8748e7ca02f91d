"""The grader's side of the sandbox: start the zygote, send it batches of cases, read plain results.

A fault in one case (a time-out, a crash, garbage on the pipe) costs that case
only: its child is killed and a new one takes the remaining cases.
"""
import atexit
import importlib.metadata
import json
import os
import queue
import select
import shutil
import signal
import site
import socket
import subprocess
import sys
import sysconfig
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from . import confine, wire
from ..catalog import CH02, REPO_ROOT

HERE = Path(__file__).resolve().parent
MAX_LINE = 64 << 20
#: Resident memory (shared pages included) a worker and its children may use. Correct JAX
#: shooting code needs 500-700 MB while it compiles; grading the reference submission peaks
#: near 570 MB for the whole process tree (bench/benchmark.py).
MEMORY_MB = 1000
OUTPUT_KEPT = 8 << 10
#: How JAX compiles in the sandbox (and, to share its compiled operations, for the reference):
#: single-threaded XLA, 64-bit, every program kept in the persistent compilation cache.
COMPILATION_ENVIRONMENT = {"JAX_PLATFORMS": "cpu", "JAX_ENABLE_X64": "1",
                           # LLVM's optimisations, and the MLIR fusion emitters (compiled fusion by fusion on a
                           # thread pool), cost more compile time than they save on these small programs.
                           "XLA_FLAGS": "--xla_cpu_multi_thread_eigen=false --xla_backend_optimization_level=0"
                                        " --xla_cpu_use_fusion_emitters=false",
                           "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0",
                           "JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES": "-1",
                           # Else the cache's folder is in the compile options, so in every key, and a
                           # program compiled for the reference would never match a student's.
                           "JAX_PERSISTENT_CACHE_ENABLE_XLA_CACHES": "none"}


@dataclass
class CallResult:
    """What one call of a student function gave.

    Parameters
    ----------
    status : str
        ``ok``, ``error`` (it raised), ``missing`` (no such function),
        ``timeout``, ``crashed`` or ``not run`` (an earlier call of its case failed).
    value : object
        The decoded return value when ``status`` is ``ok``.
    message : str
        For the feedback: the exception, or what happened to the process.
    """

    status: str
    value: object = None
    message: str = ""


@dataclass
class BatchResult:
    """Results of one batch: loading problems, and per case the results of its calls."""

    load_problems: list = field(default_factory=list)
    cases: list = field(default_factory=list)
    output: str = ""


PROJECT = "ch02_open_loop_control"
PACKAGES = ("solutions", "autograder")
#: What a checkout holds besides the packages that no worker may read (when a site folder is one).
CHECKOUT = ("build", "ch02", "tests", "examples")
PACKAGE_FOLDERS = ("site-packages", "dist-packages")


def _site_dirs():
    """Folders of installed packages the sandbox's Python searches: this interpreter's, and
    those its .pth files add (a venv that takes its third-party packages from another)."""
    paths = sysconfig.get_paths()
    found = [paths["purelib"], paths["platlib"], *(p for p in sys.path if Path(p).name in PACKAGE_FOLDERS)]
    return sorted({p for p in found if os.path.isdir(p)})


def _is_project(folder, name):
    """Whether the entry ``name`` of a site folder belongs to this project (an editable or a
    regular install: its packages, metadata, finders and path files)."""
    stem = name.split(".")[0].split("-")[0]
    if stem in PACKAGES or name.startswith("__editable__"):
        return True
    if name.lower().replace("-", "_").startswith(PROJECT):
        return True
    if name.endswith((".pth", ".egg-link")):
        try:
            text = (Path(folder) / name).read_text(errors="replace")
        except OSError:
            return False
        return any(mark in text for mark in (str(REPO_ROOT), PROJECT, *(f"/{p}" for p in PACKAGES)))
    return False


def hidden_paths(site_dirs):
    """Everything of the project in the site folders a worker sees, and in its checkout.

    Parameters
    ----------
    site_dirs : list of str
        The site folders bound into the sandbox.

    Returns
    -------
    list of str
        Files and folders a worker's root must cover, found by name and from the
        installed distribution's RECORD.
    """
    base = sysconfig.get_paths(vars={"base": sys.base_prefix, "platbase": sys.base_prefix})
    folders = sorted({*site_dirs, base["purelib"], base["platlib"], *site.getsitepackages()})
    # A checkout's packages, build and notebooks (when the grader runs from site-packages, its packages only).
    inside = any(REPO_ROOT == Path(folder).resolve() for folder in folders)
    hidden = {str(REPO_ROOT / name) for name in (*PACKAGES, *(() if inside else CHECKOUT))}
    for folder in folders:
        try:
            names = os.listdir(folder)
        except OSError:
            continue
        ours = [n for n in names if _is_project(folder, n)]
        hidden.update(os.path.join(folder, n) for n in ours)
        for name in ours:
            if name.endswith((".dist-info", ".egg-info")):  # what the install put there, from its RECORD
                files = importlib.metadata.PathDistribution(Path(folder) / name).files or ()
                # A top-level entry, or (in the __pycache__ every module shares) the file itself.
                hidden.update(os.path.join(folder, *f.parts[:2 if f.parts[0] == "__pycache__" else 1])
                              for f in files if f.parts[0] != "..")
    return sorted(hidden)


_confinement = []


def confinement():
    """The confinement this machine gives workers, found once per process.

    Returns
    -------
    tuple of str
        ``(mode, reason)`` as :func:`autograder.sandbox.confine.probe` gives them.
    """
    if not _confinement:
        _confinement.append(confine.probe())
    return _confinement[0]


class _OutputDrain(threading.Thread):
    """Reads a child's stdout/stderr to its end, keeping only the beginning."""

    def __init__(self, fd):
        super().__init__(daemon=True)
        self.fd, self.kept, self.dropped = fd, bytearray(), 0

    def run(self):
        while True:
            try:
                data = os.read(self.fd, 1 << 16)
            except OSError:
                break
            if not data:
                break
            room = OUTPUT_KEPT - len(self.kept)
            self.kept += data[:max(room, 0)]
            self.dropped += max(len(data) - max(room, 0), 0)
        os.close(self.fd)

    def text(self):
        text = self.kept.decode("utf-8", "replace")
        return text + (f"\n... ({self.dropped} more bytes of output not kept)" if self.dropped else "")


class _Writer(threading.Thread):
    """Writes JSON lines to a child's payload pipe from a thread of its own: a child that
    stops reading never blocks the grader."""

    def __init__(self, fd):
        super().__init__(daemon=True)
        self.fd, self.queue = fd, queue.Queue()
        self.start()

    def send(self, message):
        self.queue.put(json.dumps(message).encode() + b"\n")

    def close(self):
        self.queue.put(None)
        self.join(timeout=5)

    def run(self):
        try:
            while (data := self.queue.get()) is not None:
                view = memoryview(data)
                while view:
                    view = view[os.write(self.fd, view):]
        except OSError:
            pass
        finally:
            os.close(self.fd)


class Ended(EOFError):
    """The worker process ended before sending every result (its keeper says how)."""

    def __init__(self, message):
        super().__init__()
        self.signal, self.code = message.get("signal"), message.get("code")


class MemoryExceeded(Exception):
    """The worker's processes used more memory than allowed (and were stopped)."""


#: What can go wrong while waiting for a worker's message: each costs the case it happens in.
FAULTS = (TimeoutError, EOFError, ValueError, KeyError, MemoryExceeded)


def process_tree(root):
    """Pids of a process and all its descendants (read from /proc)."""
    children = _listed_children if _CHILDREN_LISTED else _scanned_children()
    found, todo = [], [root]
    while todo:
        pid = todo.pop()
        found.append(pid)
        todo.extend(children(pid))
    return found


_CHILDREN_LISTED = os.path.exists(f"/proc/self/task/{os.getpid()}/children")


def _listed_children(pid):
    """Each thread lists the children it started: a few small files, not all of /proc."""
    try:
        found = []
        for tid in os.listdir(f"/proc/{pid}/task"):
            with open(f"/proc/{pid}/task/{tid}/children") as handle:
                found.extend(int(child) for child in handle.read().split())
        return found
    except (OSError, ValueError):
        return []


def _scanned_children():
    """Children by parent, from the stat file of every process (kernels without children lists)."""
    table = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as handle:
                    ppid = int(handle.read().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            table.setdefault(ppid, []).append(int(entry))
    return lambda pid: table.get(pid, [])


def _resident_mb(root):
    """Resident memory of a process and all its descendants, in MB."""
    total = 0
    for pid in process_tree(root):
        try:
            with open(f"/proc/{pid}/statm") as handle:
                total += int(handle.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
        except (OSError, IndexError, ValueError):
            continue
    return total / 2**20


class _Lines:
    """JSON lines from a pipe, each awaited with a deadline, watching the worker's memory."""

    POLL = 0.1

    def __init__(self, fd, memory_mb):
        self.fd, self.buffer, self.memory_mb, self.worker = fd, b"", memory_mb, None

    def next(self, timeout):
        """The next message; ``Ended`` when the worker's end is reported instead."""
        message = self._next(timeout)
        if message.get("event") == "ended":
            raise Ended(message)
        return message

    def _next(self, timeout):
        deadline = time.monotonic() + timeout
        while b"\n" not in self.buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError
            ready, _, _ = select.select([self.fd], [], [], min(left, self.POLL))
            if not ready:
                if self.worker and _resident_mb(self.worker) > self.memory_mb:
                    raise MemoryExceeded
                continue
            data = os.read(self.fd, 1 << 20)
            if not data:
                raise EOFError
            self.buffer += data
            if len(self.buffer) > MAX_LINE:
                raise ValueError("a message larger than the limit")
        line, self.buffer = self.buffer.split(b"\n", 1)
        return wire.loads(line)


class Zygote:
    """The process that imports the numerical libraries once and forks a confined child for each
    run of batches.

    It never runs student code (its children do), so one zygote serves every
    submission a grading process handles. It starts loading at once; the
    first batch waits for it.
    """

    def __init__(self):
        self.home = Path(tempfile.mkdtemp(prefix="ch02-zygote-"))
        self.code_dir = self.home / "code"
        self.code_dir.mkdir()
        for name in ("inside.py", "wire.py", "confine.py"):
            shutil.copy2(HERE / name, self.code_dir / name)
        shutil.copy2(CH02 / "utils.py", self.code_dir / "utils.py")
        self.process = self.control = None
        self.ready = False
        self.mode = confinement()[0]
        self._start()

    def _environment(self):
        return {"PATH": "/usr/bin:/bin", "HOME": str(self.home), "LANG": "C.UTF-8",
                "MPLBACKEND": "Agg", "MPLCONFIGDIR": str(self.home / "mpl"), "TMPDIR": str(self.home),
                "PYTHONDONTWRITEBYTECODE": "1", **COMPILATION_ENVIRONMENT,
                # One thread each: graders run in parallel, and threaded BLAS slows SLSQP tenfold here.
                "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

    def _start(self):
        ours, theirs = socket.socketpair()
        site_dirs = _site_dirs()
        config = {"mode": self.mode, "site_dirs": site_dirs, "hidden": hidden_paths(site_dirs)}
        self.process = subprocess.Popen(
            [sys.executable, "-I", "-S", str(self.code_dir / "inside.py"), str(theirs.fileno()),
             json.dumps(config)],
            pass_fds=[theirs.fileno()], cwd=self.home, env=self._environment(),
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        theirs.close()
        self.control = ours
        self.control.settimeout(120)
        self.ready = False

    def _readline(self):
        data = b""
        while not data.endswith(b"\n"):
            part = self.control.recv(64)
            if not part:
                raise EOFError
            data += part
        return data.decode().strip()

    def fork(self):
        """A new child: ``(pid, payload_w, results_r, output_r)``; the zygote restarts if it died."""
        for attempt in range(2):
            if self.process is None or self.process.poll() is not None:
                self.close()
                self._start()
            payload_r, payload_w = os.pipe()
            results_r, results_w = os.pipe()
            output_r, output_w = os.pipe()
            try:
                if not self.ready:
                    if self._readline() != "ready":
                        raise EOFError
                    self.ready = True
                socket.send_fds(self.control, [b"run"], [payload_r, results_w, output_w])
                pid = int(self._readline())
            except (OSError, EOFError, ValueError):
                for fd in (payload_r, payload_w, results_r, results_w, output_r, output_w):
                    os.close(fd)
                self.close()  # the zygote died (a student may have killed it): start afresh
                continue
            for fd in (payload_r, results_w, output_w):
                os.close(fd)
            return pid, payload_w, results_r, output_r
        raise RuntimeError("the sandbox could not start a worker")

    def cache_folder(self, name):
        """Where the compilation cache ``name`` of a submission is, for its workers: confined, a
        tmpfs in the zygote's mount namespace (the first worker makes it); else None."""
        return None if self.mode == confine.NONE else self.home / "caches" / name

    def forget(self, folder):
        """Drop a compilation cache that :meth:`cache_folder` gave (gone anyway if the zygote died)."""
        if self.process is None or self.process.poll() is not None or not self.ready:
            return
        try:
            self.control.sendall(b"forget " + str(folder).encode())
            self._readline()
        except (OSError, EOFError):
            self.close()

    def close(self):
        """Stop the zygote process (a later fork starts another)."""
        if self.process is not None:
            self.process.kill()
            self.process.wait()
            self.process = None
        if self.control is not None:
            self.control.close()
            self.control = None


_shared = []


def shared_zygote():
    """This process's zygote, started on first use and stopped when the process exits."""
    if not _shared:
        _shared.append(Zygote())
        atexit.register(_stop_shared)
    return _shared[0]


def _stop_shared():
    for zygote in _shared:
        zygote.close()
        shutil.rmtree(zygote.home, ignore_errors=True)


class Sandbox:
    """Grading of one submission: batches of cases run by children of the shared zygote.

    Each child is confined to a work folder of its own; the children of one
    sandbox share a JAX compilation cache, so a program compiled for one
    batch is not compiled again for the next (the cache starts empty, or with
    jax's own operations compiled for the reference: nothing of one
    submission reaches another).

    Parameters
    ----------
    load_timeout : float
        Seconds a child may take to load the student's definitions.
    memory_mb : float
        Resident memory a child and its processes may use.
    seed_cache : pathlib.Path, optional
        A folder of compiled programs copied into the cache first.
    """

    def __init__(self, load_timeout=60.0, memory_mb=MEMORY_MB, seed_cache=None):
        self.load_timeout = load_timeout
        self.memory_mb = memory_mb
        self.zygote = shared_zygote()
        self.scratch = Path(tempfile.mkdtemp(prefix="ch02-grading-"))
        self.seed = str(seed_cache) if seed_cache is not None and Path(seed_cache).is_dir() else None
        self.jax_cache = self.zygote.cache_folder(self.scratch.name)
        if self.jax_cache is None:  # unconfined: on the disk, in the scratch folder
            self.jax_cache = self.scratch / "jax-cache"
            shutil.copytree(self.seed, self.jax_cache) if self.seed else self.jax_cache.mkdir()
        self.runs = 0

    # -- batches ------------------------------------------------------------
    def run(self, student, cases, reference=(), from_reference=(), given=()):
        """Run cases of calls against one namespace of student code.

        Parameters
        ----------
        student : list of dict
            The student's chunks (``cell``, ``line``, ``names``, ``source``).
        cases : list of dict
            Each ``{"calls": [...], "timeout": seconds}``; a call is
            ``{"function": name, "args": [...], "kwargs": {...}}`` with
            arguments encoded by :mod:`wire`; an argument may be
            ``{"result_of": k, "item": [i, ...]}``, an earlier call's result.
        reference : list of dict
            Reference chunks, loaded into a namespace of their own.
        from_reference : list of str
            Names the student's namespace takes from the reference namespace.
        given : list of dict
            Chunks run in the student's namespace after the student's code.

        Returns
        -------
        BatchResult
        """
        return self.run_batches(student, [{"cases": cases, "reference": reference,
                                           "from_reference": from_reference, "given": given}])[0]

    def run_batches(self, student, batches):
        """Run batches against the same student code, one after the other, in as few workers as
        faults allow.

        Each batch gets a fresh namespace of the student's code. A worker's reference
        namespace keeps what its earlier batches loaded, and the reference code of a
        batch is sent to it only when that batch starts: a batch can never see the
        reference code of the batches after it.

        Parameters
        ----------
        student : list of dict
            The student's chunks.
        batches : list of dict
            Each the keyword arguments of :meth:`run`: ``cases``, ``reference``,
            ``from_reference`` and ``given``.

        Returns
        -------
        list of BatchResult
            One per batch; a batch's ``output`` is what the workers that ran it printed.
        """
        results = [BatchResult() for _ in batches]
        position = (0, 0)
        while position[0] < len(batches):
            position = self._run_from(position, student, batches, results)
        return results

    def _run_from(self, position, student, batches, results):
        """Run from case ``position = (batch, case)`` in a new worker; returns where to go on."""
        pid, payload_w, results_r, output_r = self.zygote.fork()
        self.runs += 1
        workdir = self.scratch / f"run{self.runs}"
        workdir.mkdir()
        writer = _Writer(payload_w)
        writer.send({"student": student, "workdir": str(workdir), "jax_cache": str(self.jax_cache),
                     "seed": self.seed,  # copied into the cache by its first worker
                     # Address space, a backstop: JAX reserves far more than it touches.
                     "memory_mb": 4 * self.memory_mb})
        drain = _OutputDrain(output_r)
        drain.start()
        lines = _Lines(results_r, self.memory_mb)
        batch, start = position
        served, sent, worker = [], set(), None
        try:
            for batch in range(batch, len(batches)):
                spec, result = batches[batch], results[batch]
                cases = spec["cases"]
                served.append(result)
                new = [c for c in spec["reference"] if _key(c) not in sent]
                sent.update(_key(c) for c in new)
                writer.send({"reference": new, "from_reference": list(spec["from_reference"]),
                             "given": list(spec["given"]), "cases": cases[start:]})
                try:
                    if worker is None:
                        worker = lines.worker = lines.next(10).get("pid")
                    problems = lines.next(self.load_timeout).get("problems", [])
                except FAULTS as exc:
                    # Loading is shared by every case of a batch: when it fails, they all fail.
                    failed = _failure(exc, self.load_timeout, "loading your definitions", self.memory_mb)
                    result.cases.extend(_finish_case([], case, failed) for case in cases[start:])
                    return batch + 1, 0
                if start == 0:
                    result.load_problems = problems
                index, calls = start, []
                try:
                    for index in range(start, len(cases)):
                        calls = []
                        for _ in cases[index]["calls"]:
                            calls.append(_call_result(lines.next(cases[index].get("timeout", 30))))
                        if lines.next(5).get("event") != "case_done":
                            raise ValueError("out of step")
                        result.cases.append(calls)
                except FAULTS as exc:
                    failed = _failure(exc, cases[index].get("timeout", 30), "this call", self.memory_mb)
                    result.cases.append(_finish_case(calls, cases[index], failed))
                    return (batch, index + 1) if index + 1 < len(cases) else (batch + 1, 0)
                start = 0
            return len(batches), 0
        finally:
            _kill(worker)  # the worker first: its PID namespace, and all it started, end with it
            _kill_group(pid)
            writer.close()
            os.close(results_r)
            drain.join(timeout=5)
            shutil.rmtree(workdir, ignore_errors=True)
            output = drain.text()
            for result in served:
                result.output += output

    def cleanup(self):
        """Remove the scratch folder and the compilation cache (the shared zygote lives on)."""
        if self.zygote.mode != confine.NONE:
            self.zygote.forget(self.jax_cache)
        shutil.rmtree(self.scratch, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.cleanup()


def _key(chunk):
    return chunk["cell"], chunk["line"], chunk["source"]


def _kill(pid):
    if isinstance(pid, int) and pid > 1:
        try:
            os.kill(pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass


def _kill_group(pid):
    try:
        os.killpg(pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def _call_result(message):
    status = message.get("status")
    if status == "ok":
        return CallResult("ok", wire.decode(message.get("value")))
    if status == "missing":
        return CallResult("missing", message="the function is not defined")
    if status == "skipped":
        return CallResult("not run", message="not run: a call whose result it needs failed")
    where = f" ({message['where']})" if message.get("where") else ""
    return CallResult("error", message=f"{message.get('type', 'Exception')}: "
                                       f"{message.get('message', '')}{where}"[:400])


def _failure(exc, timeout, during, memory_mb):
    if isinstance(exc, MemoryExceeded):
        return CallResult("memory", message=f"{during} stopped: memory limit exceeded ({memory_mb} MB)")
    if isinstance(exc, TimeoutError):
        return CallResult("timeout", message=f"{during} timed out after {timeout:g} s")
    if isinstance(exc, Ended) and exc.signal is not None:
        name = signal.Signals(exc.signal).name if exc.signal in signal.Signals._value2member_map_ else exc.signal
        hint = " (the memory limit?)" if exc.signal in (signal.SIGABRT, signal.SIGSEGV, signal.SIGBUS) else ""
        return CallResult("crashed", message=f"{during} crashed: the worker process was killed by {name}{hint}")
    if isinstance(exc, EOFError):
        return CallResult("crashed", message=f"{during} ended the worker process abruptly "
                                             "(os._exit, a signal or a crash)")
    return CallResult("crashed", message="the worker sent something that is not a result")


def _finish_case(calls, case, failed):
    calls = list(calls)
    calls.append(failed)
    while len(calls) < len(case["calls"]):
        calls.append(CallResult("not run", message="not run: an earlier call in this test failed"))
    return calls

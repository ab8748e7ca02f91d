"""The grader's side of the sandbox: start the zygote, send it batches of cases, read plain results.

A fault in one case (a time-out, a crash, garbage on the pipe) costs that case
only: its child is killed and a new one takes the remaining cases. A watchdog
thread per worker checks the worker's whole process tree on a timer, whatever
its pipes carry: its memory, and its CPU time (a student's time limits count
the student's own CPU time, not the wall clock that a busy neighbour steals;
the wall clock is only a backstop for code that sleeps or blocks).

The reference's code (and the given code and drivers the grader injects,
which may hold reference-only code) is compiled here and crosses as code
objects: its source text never reaches a process that runs student code.
"""
import ast
import atexit
import base64
import builtins
import functools
import importlib.metadata
import json
import marshal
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
from pathlib import Path

from . import confine, messages, wire
from .batches import (COMPILATION_ENVIRONMENT, OUTPUT_KEPT, Connection, CpuTimeExceeded, Ended, MemoryExceeded,
                      WallTimeExceeded, backstop, run_all, serve_batches, waiting)
from ..catalog import CH02, REPO_ROOT
from ..notebooks.source import global_reads

HERE = Path(__file__).resolve().parent
#: The zygote's matplotlib folder: its font list, made once and kept (setup.sh makes it in
#: Gradescope's image); a fresh folder cost every zygote 0.2-0.3 s of rebuilding it.
FONT_CACHE = REPO_ROOT / "build" / "matplotlib"
#: Memory a worker and its children may hold: their PSS (a page shared by n processes counts 1/n
#: in each) and what their tmpfs mounts hold. Correct JAX shooting code peaks at 357 MB while it
#: compiles (the full-marks example, in the Gradescope stand-in); Gradescope's runs set a limit
#: from the container's memory instead (autograder/grade/gradescope.py).
MEMORY_MB = 1000
#: How often (seconds) the watchdog looks at a worker's process tree.
WATCH_PERIOD = 0.1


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
    """Writes lines (bytes) to a child's payload pipe from a thread of its own: a child that
    stops reading never blocks the grader."""

    def __init__(self, fd):
        super().__init__(daemon=True)
        self.fd, self.queue = fd, queue.Queue()
        self.start()

    def send(self, line):
        self.queue.put(line)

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
_PAGE = os.sysconf("SC_PAGE_SIZE")
_TICK = os.sysconf("SC_CLK_TCK")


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


def tree_usage(root):
    """Resident memory and CPU time of a process and all its descendants (their stat files only).

    Parameters
    ----------
    root : int
        A pid.

    Returns
    -------
    pids : list of int
        The processes of the tree.
    resident_mb : float
        The sum of their resident set sizes, in MB: never below their PSS (:func:`tree_pss_mb`),
        which costs a hundred times more to read.
    cpu_seconds : float
        Their user and system time, with that of their children that have
        ended and were waited for (utime + stime + cutime + cstime).
    """
    pids, pages, ticks = process_tree(root), 0, 0
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat") as handle:
                fields = handle.read().rsplit(")", 1)[1].split()
            ticks += sum(int(f) for f in fields[11:15])
            pages += int(fields[21])
        except (OSError, IndexError, ValueError):
            continue
    return pids, pages * _PAGE / 2**20, ticks / _TICK


def tree_pss_mb(pids):
    """Proportional set size of processes, in MB.

    A page shared by n processes counts 1/n in each, so the zygote's libraries, inherited
    by every process a worker forks, count once; a process whose kernel gives no PSS
    counts its resident memory.

    Parameters
    ----------
    pids : list of int

    Returns
    -------
    float
    """
    kilobytes = 0
    for pid in pids:
        try:
            with open(f"/proc/{pid}/smaps_rollup") as handle:
                kilobytes += next(int(line.split()[1]) for line in handle if line.startswith("Pss:"))
        except (OSError, StopIteration, ValueError):
            try:
                with open(f"/proc/{pid}/statm") as handle:
                    kilobytes += int(handle.read().split()[1]) * _PAGE // 1024
            except (OSError, IndexError, ValueError):
                continue
    return kilobytes / 1024


def tmpfs_mb(pid, paths):
    """What the memory file systems at ``paths`` of a worker's root hold, in MB.

    Files in a tmpfs are memory that no process's PSS shows. The paths are read
    through ``/proc/<pid>/root``, as the worker sees them; 0 while the worker's
    root is still this process's (before it has built its own, student code has
    not run, and the paths would name the host's file systems).

    Parameters
    ----------
    pid : int
        The worker.
    paths : list of str
        Absolute paths inside the worker's root.

    Returns
    -------
    float
    """
    try:
        theirs, ours = os.stat(f"/proc/{pid}/root/"), os.stat("/proc/self/root/")
    except OSError:
        return 0.0
    if (theirs.st_dev, theirs.st_ino) == (ours.st_dev, ours.st_ino):
        return 0.0
    used = 0
    for path in paths:
        try:
            fs = os.statvfs(f"/proc/{pid}/root{path}")
        except OSError:
            continue
        used += (fs.f_blocks - fs.f_bfree) * fs.f_frsize
    return used / 2**20


def _kill_tree(pids):
    for pid in pids:
        _kill(pid)


class _Watchdog(threading.Thread):
    """Looks at a worker's process tree on a timer and stops it at the first limit it passes.

    The reader arms it for each message it awaits (:meth:`arm`) with that wait's
    CPU time limit; the watchdog stops the whole tree when it holds more
    memory (PSS) than allowed, has used more CPU time than the limit since
    it was armed, or has waited past the wall-clock backstop, and keeps why in
    ``verdict`` (an exception for the reader to raise). The memory it holds is the
    tree's PSS plus what its memory file systems hold (``tmpfs``); the PSS is read
    only when the resident memory, its upper bound, is over the limit.

    Parameters
    ----------
    memory_mb : float
        Memory the tree may hold.
    tmpfs : list of str
        The writable memory file systems in the worker's root (its /tmp, the compilation cache).
    """

    def __init__(self, memory_mb, tmpfs=()):
        super().__init__(daemon=True)
        self.memory_mb, self.tmpfs, self.root, self.verdict = memory_mb, tmpfs, None, None
        self._lock, self._halt = threading.Lock(), threading.Event()
        self._limit = self._cpu_start = self._wall_start = None
        self.start()

    def watch(self, root):
        """Start watching the tree under ``root`` (the worker's pid)."""
        with self._lock:
            self.root = root

    def arm(self, cpu_seconds):
        """Give the coming wait a CPU time limit (and its wall-clock backstop) from now."""
        cpu = tree_usage(self.root)[2] if self.root else 0.0  # the stat files only: cheap
        with self._lock:
            self._limit, self._cpu_start, self._wall_start = cpu_seconds, cpu, time.monotonic()

    def stop(self):
        self._halt.set()
        self.join(timeout=5)

    def run(self):
        while not self._halt.wait(WATCH_PERIOD):
            with self._lock:
                if self.root is None or self.verdict is not None or self._limit is None:
                    continue
                pids, resident, cpu = tree_usage(self.root)
                used, waited = cpu - self._cpu_start, time.monotonic() - self._wall_start
                held = tmpfs_mb(self.root, self.tmpfs)
                if resident + held > self.memory_mb and tree_pss_mb(pids) + held > self.memory_mb:
                    self.verdict = MemoryExceeded()
                elif used > self._limit:
                    self.verdict = CpuTimeExceeded()
                elif waited > backstop(self._limit):
                    self.verdict = WallTimeExceeded(waited, used)
                else:
                    continue
                _kill_tree(pids)  # the worker first: its PID namespace, and all it started, end with it


class _Lines:
    """A worker's messages from a pipe, each awaited under a CPU time limit that a watchdog enforces.

    Parameters
    ----------
    fd : int
        The read end of the results pipe.
    watchdog : _Watchdog
    """

    POLL = 0.5

    def __init__(self, fd, watchdog):
        self.fd, self.buffer, self.watchdog = fd, bytearray(), watchdog

    def next(self, cpu_seconds, until):
        """The next message (:func:`messages.read`), awaited for at most ``cpu_seconds`` of the
        worker's CPU time, and not past the notebook's deadline ``until`` (``time.monotonic``).

        Raises
        ------
        Ended
            The worker's end is reported instead.
        MemoryExceeded, CpuTimeExceeded, WallTimeExceeded
            The watchdog stopped the worker.
        TimeoutError
            No message before the wall-clock backstop (no worker to watch yet).
        NotebookTimeExceeded
            No message before the deadline.
        EOFError, wire.DecodeError
            The pipe closed, or the line is not a worker's message.
        """
        self.watchdog.arm(cpu_seconds)
        seconds, timeout = waiting(cpu_seconds, until, 2 * WATCH_PERIOD)
        try:
            message = self._next(seconds)
        except TimeoutError:
            raise self.watchdog.verdict or timeout() from None
        except EOFError:
            # The watchdog's kill closes the pipe (or ends the keeper's wait): say why.
            raise self.watchdog.verdict or sys.exc_info()[1]
        if message["event"] == "ended":
            raise self.watchdog.verdict or Ended(message)
        return message

    def _next(self, timeout):
        deadline = time.monotonic() + timeout
        while (end := self.buffer.find(b"\n")) < 0:
            if len(self.buffer) > wire.MAX_MESSAGE:
                raise wire.DecodeError(f"a message over the size limit ({wire.MAX_MESSAGE} bytes)")
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError
            ready, _, _ = select.select([self.fd], [], [], min(left, self.POLL))
            if ready:
                data = os.read(self.fd, 1 << 16)
                if not data:
                    raise EOFError
                self.buffer += data
        line = bytes(self.buffer[:end])
        del self.buffer[:end + 1]
        return messages.read(line)


@functools.lru_cache(maxsize=4096)
def _compiled(filename, line, source):
    """A chunk compiled here, at its own line, as base64 of its marshalled code object."""
    code = compile("\n" * (line - 1) + source, filename, "exec", dont_inherit=True)
    return base64.b64encode(marshal.dumps(code)).decode("ascii")


def _compile(chunks, filename):
    """Chunks of trusted code as the worker loads them: names and code, no source."""
    return [{"cell": c["cell"], "names": list(c["names"]),
             "code": _compiled(filename.format(cell=c["cell"] + 1), c["line"], c["source"])} for c in chunks]


def _given_program(chunks):
    """The given code and drivers of a batch, for a namespace of their own in the worker.

    They run with their own module globals (the reference module's imports and
    constants, in ``chunks``), so they work whatever the student imported,
    renamed or shadowed. ``given_reads``: the globals they read and do not
    define (the graded functions), taken from the student's namespace;
    ``given_exports``: the functions and classes they define, put into it.
    """
    defined, reads, exports = set(), set(), []
    for chunk in chunks:
        chunk_reads, defines_code = _facts(chunk["source"])
        defined |= set(chunk["names"])
        reads |= chunk_reads
        exports.extend(chunk["names"] if defines_code else [])
    return {"given": _compile(chunks, "<given>"), "given_exports": exports,
            "given_reads": sorted(reads - defined - set(dir(builtins)))}


@functools.lru_cache(maxsize=4096)
def _facts(source):
    """The globals a chunk reads, and whether it defines a function or a class."""
    definitions = (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)
    return frozenset(global_reads(source)), any(isinstance(n, definitions) for n in ast.parse(source).body)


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
        for name in ("inside.py", "calls.py", "messages.py", "wire.py", "confine.py"):
            shutil.copy2(HERE / name, self.code_dir / name)
        for name in ("utils.py", "check.py"):  # what the notebooks import from ch02/
            shutil.copy2(CH02 / name, self.code_dir / name)
        self.process = self.control = None
        self.ready = False
        self.mode = confinement()[0]
        self._start()

    def _environment(self):
        return {"PATH": "/usr/bin:/bin", "HOME": str(self.home), "LANG": "C.UTF-8",
                "MPLBACKEND": "Agg", "MPLCONFIGDIR": str(FONT_CACHE), "TMPDIR": str(self.home),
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
        Seconds of CPU time a child may take to load the student's definitions.
    memory_mb : int
        Memory a child and all its processes may hold together (PSS and their tmpfs
        mounts, whole MB: their address space is limited to four times as much).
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
        #: Reference functions its workers received (``run.py`` adds them): the cache, and any
        #: worker running later batches, may keep them.
        self.reference_sent = set()

    # -- batches ------------------------------------------------------------
    def run(self, student, cases, reference=(), from_reference=(), given=()):
        """Run cases of calls against one namespace of student code.

        Parameters
        ----------
        student : list of dict
            The student's chunks (``cell``, ``line``, ``names``, ``source``).
        cases : list of dict
            Each ``{"calls": [...], "timeout": seconds}`` (of CPU time per call, the
            wall clock stopping at ``backstop(timeout)``); a call is
            ``{"function": name, "args": [...], "kwargs": {...}}`` with
            arguments encoded by :mod:`wire`; an argument may be
            ``{"result_of": k, "item": [i, ...]}``, an earlier call's result.
        reference : list of dict
            Reference chunks (source), compiled here and loaded as code into a
            namespace of their own.
        from_reference : list of str
            Names the student's namespace takes from the reference namespace.
        given : list of dict
            Chunks of trusted code (source) compiled here and run after the
            student's code in a namespace of their own, as module globals of the
            functions they define: the globals they read and do not define come
            from the student's namespace, and the functions and classes they
            define are put into it.

        Returns
        -------
        BatchResult
        """
        return self.run_batches(student, [{"cases": cases, "reference": reference,
                                           "from_reference": from_reference, "given": given}])[0]

    def run_batches(self, student, batches, until=None):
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
        until : float, optional
            The notebook's deadline (``time.monotonic``,
            :func:`autograder.sandbox.batches.notebook_deadline`): the same for every call that grades
            one notebook; default a deadline of this call's own.

        Returns
        -------
        list of BatchResult
            One per batch.
        """
        return run_all(batches, lambda position, results, until: self._run_from(position, student, batches,
                                                                                 results, until), until)

    def _run_from(self, position, student, batches, results, until):
        """Run from case ``position = (batch, case)`` in a new worker until the deadline ``until``;
        returns where to go on."""
        pid, payload_w, results_r, output_r = self.zygote.fork()
        self.runs += 1
        workdir = self.scratch / f"run{self.runs}"
        workdir.mkdir()
        writer = _Writer(payload_w)
        writer.send(messages.setup(student, str(workdir), str(self.jax_cache),
                                   self.seed,  # copied into the cache by its first worker
                                   # Address space, a backstop: JAX reserves far more than it touches.
                                   memory_mb=4 * self.memory_mb))
        drain = _OutputDrain(output_r)
        drain.start()
        # Confined, the worker's /tmp and the cache are memory file systems: what they hold counts.
        watchdog = _Watchdog(self.memory_mb, () if self.zygote.mode == confine.NONE else ["/tmp", str(self.jax_cache)])
        lines = _Lines(results_r, watchdog)
        sent, worker = set(), []

        def batch_message(spec, count):
            new = [c for c in spec["reference"] if _key(c) not in sent]
            sent.update(_key(c) for c in new)
            return messages.batch(count, _compile(new, "<reference>"), spec["from_reference"],
                                  **_given_program(spec["given"]))

        def started(until):
            if not worker:
                worker.append(messages.expect(lines.next(10, until), "started")["pid"])
                watchdog.watch(worker[0])

        try:
            return serve_batches(position, batches, results, Connection(
                batch_message, writer.send, lines.next, started, drain.text), self.load_timeout, self.memory_mb,
                until)
        finally:
            watchdog.stop()
            _kill(worker[0] if worker else None)  # the worker first: its PID namespace, and all it started, end with it
            _kill_group(pid)
            writer.close()
            os.close(results_r)
            drain.join(timeout=5)
            shutil.rmtree(workdir, ignore_errors=True)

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



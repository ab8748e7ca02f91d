"""The sandbox side: a zygote that imports the numerical libraries once, then forks
a child per run of batches; the child loads the student's code afresh for each batch
(and the reference code the batch needs, when the batch starts) and runs its calls.

It runs as a script (``python -I -S inside.py``) beside ``wire.py`` only, with
the third-party site-packages on its path and neither the grader nor the
solutions package importable. It reports nothing but plain data: the values
the student's functions returned, as JSON lines. The reference's code, and
the given code and drivers, arrive compiled (marshalled code objects from the
grader, which runs the same interpreter): their source text never comes here.
"""
import base64
import io
import json
import marshal
import os
import signal
import socket
import sys
import traceback
import warnings

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # wire and confine, beside this file
import confine  # noqa: E402

PRELOAD = ("numpy", "scipy.integrate", "scipy.optimize", "scipy.linalg", "jax", "jax.numpy",
           "jax.experimental.ode", "matplotlib", "matplotlib.pyplot")
BLOCKED = ("solutions", "autograder")
_FAILED = object()


class _BlockGraderImports:
    """Meta-path finder that refuses the grader's own packages."""

    @staticmethod
    def find_spec(name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ModuleNotFoundError(f"No module named {name!r}")
        return None


def _preload():
    import importlib
    for name in PRELOAD:
        try:
            importlib.import_module(name)
        except Exception:  # a missing optional library only costs the students who use it
            pass


def _describe(exc):
    """Exception type and a one-line message, short."""
    if isinstance(exc, MemoryError):
        return {"type": "MemoryError", "message": "memory limit exceeded"}
    try:
        text = str(exc).strip().splitlines()
    except BaseException:  # a hostile __str__
        text = ["(the exception's message could not be read)"]
    return {"type": type(exc).__name__[:100], "message": (text[0] if text else "")[:300]}


def _student_frame(exc):
    """Where in the student's code the exception was raised (cell and line), if there; first, when
    it was raised further in, inside reference code (the grader's run.py reads these words)."""
    frames = traceback.extract_tb(exc.__traceback__)
    for depth in range(len(frames) - 1, -1, -1):
        if frames[depth].filename.startswith("<cell"):
            where = f"{frames[depth].filename[1:-1]}, line {frames[depth].lineno}"
            if any(frame.filename == "<reference>" for frame in frames[depth + 1:]):
                return "inside the reference code standing in for your other functions, called from " + where
            return where
    return None


def _load(chunks, namespace, filename):
    """Run chunks in a namespace: the student's from source, trusted ones from their compiled code."""
    problems = []
    for chunk in chunks:
        try:
            if "code" in chunk:  # compiled by the grader: no source text comes here
                code = marshal.loads(base64.b64decode(chunk["code"]))
            else:
                code = compile("\n" * (chunk["line"] - 1) + chunk["source"],
                               filename.format(cell=chunk["cell"] + 1), "exec")
            exec(code, namespace)
        except BaseException as exc:  # SystemExit too: a definition must not end the batch
            problems.append({"names": chunk["names"], **_describe(exc)})
    return problems


class _Skipped(Exception):
    """An argument is the result of an earlier call that failed."""


def _resolve(arg, results, decode):
    if isinstance(arg, dict) and "result_of" in arg:
        value = results[arg["result_of"]]
        if value is _FAILED:
            raise _Skipped
        for i in arg.get("item", []):
            value = value[i]
        return value
    return decode(arg)


def _run_child(setup, stream, results_fd):
    """Run groups of cases, read one line at a time: the grader sends the next group (and the
    reference code it needs, compiled) only when the previous one is done."""
    from wire import decode, dumps, result_line  # after the fork: the zygote imported it already

    out = os.fdopen(results_fd, "wb", buffering=0)

    def send(message):
        out.write(message if isinstance(message, bytes) else dumps(message))

    reference = {"__name__": "reference"}
    settings = _process_settings()
    while True:
        line = stream.readline()
        if not line:
            break
        _restore(settings)  # what one batch's calls changed there, the next batch does not inherit
        group = json.loads(line)
        del line
        _load(group.pop("reference"), reference, "<reference>")
        student = {"__name__": "__main__"}  # afresh: names taken from the reference before are the student's again
        problems = _load(setup["student"], student, "<cell {cell}>")
        for name in group.get("from_reference", []):
            if name in reference:
                student[name] = reference[name]
        _load_given(group, student)
        send({"event": "loaded", "problems": problems})
        _run_cases(group["cases"], student, send, decode, result_line)
    out.close()


def _load_given(group, student):
    """Run the given code and drivers with module globals of their own (their own imports and
    constants), the graded names they read bound to the student's, and put what they define
    into the student's namespace."""
    given = {"__name__": "given"}
    for name in group.get("given_reads", []):
        if name in student:
            given[name] = student[name]
    _load(group.get("given", []), given, "<given>")
    for name in group.get("given_exports", []):
        if name in given:
            student[name] = given[name]


def _process_settings():
    """numpy's error handling, the warning filters and jax's flags, as the worker starts."""
    import numpy
    jax = sys.modules.get("jax")
    return numpy.geterr(), list(warnings.filters), dict(jax.config.values) if jax else {}


def _restore(settings):
    import numpy
    errors, filters, flags = settings
    numpy.seterr(**errors)
    warnings.filters[:] = filters
    if flags:
        config = sys.modules["jax"].config
        for name, value in flags.items():
            if config.values.get(name) != value:
                try:
                    config.update(name, value)
                except Exception:  # a flag that cannot change any more stays as it is
                    pass


def _run_cases(cases, student, send, decode, result_line):
    """Run the calls of each case, sending one message per call and one at the end of each case."""
    for case in cases:
        results = []
        for call in case["calls"]:
            function = student.get(call["function"])
            if not callable(function):
                send({"event": "result", "status": "missing"})
                results.append(_FAILED)
                continue
            try:
                args = [_resolve(a, results, decode) for a in call["args"]]
                kwargs = {k: _resolve(v, results, decode) for k, v in call.get("kwargs", {}).items()}
                value = function(*args, **kwargs)
                line = result_line(value)  # before the value counts as a result: encoding it may fail
                results.append(value)
                send(line)
            except _Skipped:
                results.append(_FAILED)
                send({"event": "result", "status": "skipped"})
            except BaseException as exc:
                results.append(_FAILED)
                send({"event": "result", "status": "error", "where": _student_frame(exc),
                      **_describe(exc)})

        send({"event": "case_done"})


def _child(payload_fd, results_fd, output_fd, control, config):
    """A keeper process that enters the worker's namespaces, starts the worker, waits for it,
    and says how it ended."""
    from wire import dumps

    try:
        control.close()
        os.setsid()
        signal.signal(signal.SIGCHLD, signal.SIG_DFL)
        devnull = os.open(os.devnull, os.O_RDONLY)
        os.dup2(devnull, 0)
        os.dup2(output_fd, 1)
        os.dup2(output_fd, 2)
        stream = os.fdopen(payload_fd, "rb")
        setup = json.loads(stream.readline())
        confine.prefer_as_oom_victim()  # the keeper and the worker: never the grader
        identity = None
        if config["mode"] != confine.NONE:
            confine.keep_cache(setup["jax_cache"], setup.get("seed"))  # in the zygote's mount namespace
            identity = confine.enter(config["mode"])
        go_r, go_w = os.pipe()
        pid = os.fork()
        if pid == 0:
            os.close(go_w)
            os.read(go_r, 1)  # wait until the keeper has reported this process's pid
            _worker(setup, stream, results_fd, config, identity)
        os.close(go_r)
        stream.close()
        os.write(results_fd, dumps({"event": "started", "pid": pid}))
        os.close(go_w)
        _, status = os.waitpid(pid, 0)
        if os.WIFSIGNALED(status):
            os.write(results_fd, dumps({"event": "ended", "signal": os.WTERMSIG(status)}))
        elif os.WEXITSTATUS(status) != 0:
            os.write(results_fd, dumps({"event": "ended", "code": os.WEXITSTATUS(status)}))
    except BaseException as exc:  # never run student code unconfined: the run fails instead
        os.write(2, f"the sandbox could not start a confined worker: {exc}\n".encode())
        os.write(results_fd, dumps({"event": "ended", "code": 70}))
    os._exit(0)


def _use_compilation_cache(folder):
    """Keep JAX's compiled programs in this submission's cache (the zygote compiled nothing yet)."""
    jax = sys.modules.get("jax")
    if jax is not None:
        jax.config.update("jax_compilation_cache_dir", folder)


def _worker(setup, stream, results_fd, config, identity):
    """The process that runs student code: confined, limited, without privileges.

    ``identity`` is the ``(uid, gid)`` to run as inside the worker's namespaces,
    or None when there are none (then it runs unconfined, in its work folder).
    """
    workdir, cache = setup["workdir"], setup["jax_cache"]
    try:
        if identity is not None:
            if config["mode"] == confine.ROOT:  # the cache becomes this worker's (each has a uid of its own)
                for folder, folders, files in os.walk(cache):
                    os.lchown(folder, *identity)
                    for name in files:
                        os.lchown(os.path.join(folder, name), *identity)
            code_dir = os.path.dirname(os.path.abspath(__file__))
            confine.build_root(workdir, [sys.base_prefix, *config["site_dirs"], code_dir],
                               hidden=config["hidden"], writable=[cache])
            workdir = "/tmp"
        os.chdir(workdir)
        # Nothing of the grader's environment: the zygote's own (made from nothing) with this home.
        os.environ.update(HOME=workdir, TMPDIR=workdir, MPLCONFIGDIR=workdir + "/.matplotlib")
        if "tempfile" in sys.modules:
            sys.modules["tempfile"].tempdir = None
        _use_compilation_cache(cache)
        confine.set_limits(setup["memory_mb"], confined=identity is not None)
        if identity is not None:
            confine.drop_privileges(*identity)
            confine.stay_in_session()
        sys.stdout = io.TextIOWrapper(os.fdopen(1, "wb", buffering=0), write_through=True)
        sys.stderr = sys.stdout
        _run_child(setup, stream, results_fd)
    finally:
        os._exit(0)


def main():
    control = socket.socket(fileno=int(sys.argv[1]))
    config = json.loads(sys.argv[2])
    if config["mode"] != confine.NONE:
        confine.enter_zygote(config["mode"])  # single-threaded still, as a new user namespace needs
    sys.path.extend(config["site_dirs"])
    sys.meta_path.insert(0, _BlockGraderImports)
    _preload()
    import wire  # noqa: F401  (loaded before forking, as is confine)
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)  # children are reaped by the kernel
    control.sendall(b"ready\n")
    while True:
        try:
            message, fds, _, _ = socket.recv_fds(control, 1024, 3)
        except OSError:
            return
        if not message:
            return
        if message.startswith(b"forget "):  # a submission is graded: its compilation cache goes
            try:
                confine.drop_cache(message[7:].decode())
            except OSError:
                pass
            control.sendall(b"forgotten\n")
            continue
        pid = os.fork()
        if pid == 0:
            _child(*fds, control, config)
        for fd in fds:
            os.close(fd)
        control.sendall(f"{pid}\n".encode())


if __name__ == "__main__":
    main()

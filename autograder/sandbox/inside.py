"""The sandbox side: a zygote that imports the numerical libraries once, then forks
a child per run of batches; the child loads the student's code afresh for each batch
(and the reference code the batch needs, when the batch starts) and runs its calls.

It runs as a script (``python -I -S inside.py``) beside the other files the
grader copies into its code folder (``Zygote.code_dir``): ``calls.py`` (loading
and running, shared with the self-check), ``messages.py`` (what crosses the
pipes), ``wire.py``, ``confine.py``, and the ``utils.py`` and ``check.py`` the
notebooks import; with the third-party site-packages on its path and neither
the grader nor the solutions package importable. It reports nothing but plain
data: the values the student's functions returned, as JSON lines. The reference's code, and
the given code and drivers, arrive compiled (marshalled code objects from the
grader, which runs the same interpreter): their source text never comes here.
"""
import io
import json
import os
import signal
import socket
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # calls, messages, wire, confine, beside this file
import confine  # noqa: E402

PRELOAD = ("numpy", "scipy.integrate", "scipy.optimize", "scipy.linalg", "jax", "jax.numpy",
           "jax.experimental.ode", "matplotlib", "matplotlib.pyplot")
BLOCKED = ("solutions", "autograder")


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


def _run_child(setup, stream, results_fd):
    """Serve the grader's batches, the results on their own pipe."""
    from calls import serve  # after the fork: the zygote imported it already

    out = os.fdopen(results_fd, "wb", buffering=0)
    serve(setup["student"], stream, out.write)
    out.close()


def _child(payload_fd, results_fd, output_fd, control, config):
    """A keeper process that enters the worker's namespaces, starts the worker, waits for it,
    and says how it ended."""
    import messages  # the zygote imported it already (with numpy, once the site folders were on the path)

    try:
        control.close()
        os.setsid()
        signal.signal(signal.SIGCHLD, signal.SIG_DFL)
        devnull = os.open(os.devnull, os.O_RDONLY)
        os.dup2(devnull, 0)
        os.dup2(output_fd, 1)
        os.dup2(output_fd, 2)
        stream = os.fdopen(payload_fd, "rb")
        setup = messages.read_graders("setup", stream.readline())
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
        os.write(results_fd, messages.started(pid))
        os.close(go_w)
        _, status = os.waitpid(pid, 0)
        if os.WIFSIGNALED(status):
            os.write(results_fd, messages.ended(signal=os.WTERMSIG(status)))
        elif os.WEXITSTATUS(status) != 0:
            os.write(results_fd, messages.ended(code=os.WEXITSTATUS(status)))
    except BaseException as exc:  # never run student code unconfined: the run fails instead
        os.write(2, f"the sandbox could not start a confined worker: {exc}\n".encode())
        os.write(results_fd, messages.ended(code=70))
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
    import calls  # noqa: F401  (loaded before forking, as are messages, wire and confine)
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

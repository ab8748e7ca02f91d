"""Running a student's functions for the self-check: plain child processes, on any system.

The student's code is their own, on their own machine, so it needs no
confinement; what it needs is to work where the sandbox cannot (macOS,
Windows): a child started with :mod:`subprocess` (no fork), results read by a
thread (no ``select`` on pipes, no /proc, no file descriptors passed), time
limits kept by the parent on the wall clock. The batches and their faults are
handled by the sandbox's own loop (:func:`autograder.sandbox.batches.serve_batches`),
so a time-out or a crash costs one check, as in grading.
"""
import os
import queue
import shutil
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

from ..sandbox import messages, wire
from ..sandbox.batches import COMPILATION_ENVIRONMENT, OUTPUT_KEPT, Connection, run_all, serve_batches, waiting

CHILD = Path(__file__).resolve().parent / "child.py"


class _Reader(threading.Thread):
    """Reads a child's results, one line at a time, into a queue (EOF as None)."""

    def __init__(self, stream):
        super().__init__(daemon=True)
        self.stream, self.lines = stream, queue.Queue()
        self.start()

    def run(self):
        while True:
            line = self.stream.readline(wire.MAX_MESSAGE + 1)
            self.lines.put(line or None)
            if not line:
                return

    def next(self, limit, until):
        seconds, timeout = waiting(limit, until)
        try:
            line = self.lines.get(timeout=seconds)
        except queue.Empty:
            raise timeout from None
        if line is None:
            raise EOFError
        if not line.endswith(b"\n"):
            raise wire.DecodeError(f"a message over the size limit ({wire.MAX_MESSAGE} bytes)")
        return messages.read(line[:-1])


class _Output(threading.Thread):
    """Keeps the beginning of what the child prints."""

    def __init__(self, stream):
        super().__init__(daemon=True)
        self.stream, self.kept = stream, bytearray()
        self.start()

    def run(self):
        while data := self.stream.read(1 << 14):
            self.kept += data[:max(OUTPUT_KEPT - len(self.kept), 0)]

    def text(self):
        return self.kept.decode("utf-8", "replace")


class LocalRunner:
    """Runs batches of calls in plain child processes, as :class:`autograder.sandbox.session.Sandbox`
    does in confined ones (the same interface, for batches without reference code).

    Parameters
    ----------
    load_timeout : float
        Seconds a child may take to load the student's definitions.
    """

    def __init__(self, load_timeout=60.0):
        self.load_timeout = load_timeout
        self.scratch = Path(tempfile.mkdtemp(prefix="ch02-check-"))
        self.reference_sent = set()  # as Sandbox's; stays empty: no reference here

    def run_batches(self, student, batches, until=None):
        """Run batches against the same student code, one after the other.

        Parameters
        ----------
        student : list of dict
            The student's chunks.
        batches : list of dict
            Each ``cases`` (and ``reference``, ``from_reference``, ``given``, which must be empty:
            the self-check has no reference).
        until : float, optional
            The notebook's deadline (``time.monotonic``,
            :func:`autograder.sandbox.batches.notebook_deadline`): the same for every call that grades
            one notebook; default a deadline of this call's own.

        Returns
        -------
        list of BatchResult
        """
        return run_all(batches, lambda position, results, until: self._run_from(position, student, batches,
                                                                                 results, until), until)

    def _run_from(self, position, student, batches, results, until):
        # JAX computes as in grading: 64-bit, on the CPU (the notebooks' own jax.config calls are
        # module-level statements, which are not run).
        env = {**os.environ, **COMPILATION_ENVIRONMENT, "MPLBACKEND": "Agg", "PYTHONDONTWRITEBYTECODE": "1",
               "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
        process = subprocess.Popen([sys.executable, str(CHILD)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE, cwd=self.scratch, env=env)
        reader, output = _Reader(process.stdout), _Output(process.stderr)

        def send(line):
            try:
                process.stdin.write(line)
                process.stdin.flush()
            except OSError:  # the child has ended: reading its results says how
                pass

        def batch_message(spec, count):
            assert not (spec["reference"] or spec["from_reference"] or spec["given"]), "no reference here"
            return messages.batch(count)

        send(messages.setup(student))
        try:
            return serve_batches(position, batches, results,
                                 Connection(batch_message, send, reader.next, lambda until: None, output.text),
                                 self.load_timeout, memory_mb=0, until=until)
        finally:
            process.kill()
            process.wait()
            for stream in (process.stdin, process.stdout, process.stderr):
                stream.close()
            output.join(timeout=5)

    def cleanup(self):
        """Remove the scratch folder."""
        shutil.rmtree(self.scratch, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.cleanup()

"""The self-check's worker: a plain child process that runs a student's functions.

Started by :mod:`autograder.check.local` as ``python child.py`` on any system:
no fork, no /proc, no file descriptors passed, no confinement (the code is the
student's own, on their own machine). It reads the student's chunks and then
each batch (its header, then one case a line) on standard input (:mod:`autograder.sandbox.messages`), and writes the results as JSON lines on
its standard output; what the student's code prints goes to standard error.
"""
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [os.path.join(HERE, os.pardir, "sandbox"),  # calls, messages and wire
                os.path.join(HERE, os.pardir, os.pardir, "ch02")]  # what the notebooks import: utils, check
import calls  # noqa: E402
import messages  # noqa: E402


def main():
    results = os.fdopen(os.dup(1), "wb", buffering=0)
    os.dup2(2, 1)  # the student's prints must not mix with the results
    sys.stdout = sys.stderr
    stream = sys.stdin.buffer
    setup = messages.read_graders("setup", stream.readline())
    calls.serve(setup["student"], stream, results.write)


if __name__ == "__main__":
    main()

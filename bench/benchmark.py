"""Grading speed and memory, measured side by side with a baseline in one run.

Prints, for one complete (solved) submission:
  1. wall time of `python -m autograder grade` on it, next to executing its five
     notebooks with `jupyter nbconvert --execute` (the floor of notebook-running graders);
  2. wall time of grading 16 copies with --jobs 1 and with --jobs 2;
  3. peak memory (PSS, and RSS) of the whole process tree while grading one submission.

Usage: .venv/bin/python bench/benchmark.py  (or `make bench`)
"""
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from autograder.assign.solved import build_solved  # noqa: E402
from autograder.catalog import NOTEBOOKS  # noqa: E402
from autograder.grade.expected import ensure_expected  # noqa: E402
from autograder.sandbox.session import process_tree  # noqa: E402

PYTHON = sys.executable
COPIES = 16


def memory_kb(pid):
    """(PSS, RSS) of one process in kB, zeros when it is gone or unreadable."""
    try:
        fields = dict(line.split(":", 1) for line in open(f"/proc/{pid}/smaps_rollup").read().splitlines()[1:])
        return int(fields["Pss"].split()[0]), int(fields["Rss"].split()[0])
    except (OSError, KeyError, ValueError):
        return 0, 0


def run(command, sample_memory=False, env=None):
    """Wall time of a command and, optionally, the peak PSS and RSS of its process tree (MB)."""
    started = time.perf_counter()
    process = subprocess.Popen(command, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                               env={**os.environ, **(env or {})})
    peak = [0, 0]
    if sample_memory:
        def sample():
            while process.poll() is None:
                totals = [sum(v) for v in zip(*(memory_kb(p) for p in process_tree(process.pid)))] or [0, 0]
                peak[0], peak[1] = max(peak[0], totals[0]), max(peak[1], totals[1])
                time.sleep(0.05)
        sampler = threading.Thread(target=sample)
        sampler.start()
    if process.wait() != 0:
        raise SystemExit(f"failed: {' '.join(map(str, command))}")
    elapsed = time.perf_counter() - started
    if sample_memory:
        sampler.join()
    return elapsed, peak[0] / 1024, peak[1] / 1024


def main():
    work = Path(tempfile.mkdtemp(prefix="ch02-bench-"))
    try:
        build_solved(work / "solved")
        one = work / "one" / "student"
        one.mkdir(parents=True)
        for nb in NOTEBOOKS:
            shutil.copy(work / "solved" / nb.path, one / nb.filename)
        many = work / "many"
        for k in range(COPIES):
            shutil.copytree(one, many / f"student{k:02d}")

        # The reference's values are computed once per grader version, not per submission:
        # compute them before timing, as any run after the first finds them.
        ensure_expected()
        notebooks = [str(work / "solved" / nb.path) for nb in NOTEBOOKS]
        baseline, _, _ = run([PYTHON, "-m", "jupyter", "nbconvert", "--execute", "--to", "notebook",
                              "--output-dir", str(work / "executed"), *notebooks],
                             env={"MPLBACKEND": "Agg"})
        grade = [PYTHON, "-m", "autograder", "grade"]
        single, pss, rss = run([*grade, str(one.parent), "--out", str(work / "out1"), "--jobs", "1"],
                               sample_memory=True)
        serial, _, _ = run([*grade, str(many), "--out", str(work / "out16a"), "--jobs", "1"])
        parallel, _, _ = run([*grade, str(many), "--out", str(work / "out16b"), "--jobs", "2"])
    finally:
        shutil.rmtree(work, ignore_errors=True)

    rows = [
        ("one submission: nbconvert --execute of its 5 notebooks", f"{baseline:.1f} s", "baseline"),
        ("one submission: python -m autograder grade", f"{single:.1f} s",
         f"{single / baseline:.2f} x baseline (target <= 0.5)"),
        (f"{COPIES} submissions, --jobs 1", f"{serial:.1f} s", ""),
        (f"{COPIES} submissions, --jobs 2", f"{parallel:.1f} s",
         f"speed-up {serial / parallel:.2f} (target >= 1.7)"),
        ("peak memory, grading one submission (PSS of the process tree)", f"{pss:.0f} MB",
         f"RSS sum {rss:.0f} MB (target <= 768 MB)"),
    ]
    width = max(len(r[0]) for r in rows)
    print(f"{'measurement'.ljust(width)}  {'value':>9}  comparison")
    for name, value, note in rows:
        print(f"{name.ljust(width)}  {value:>9}  {note}")


if __name__ == "__main__":
    main()

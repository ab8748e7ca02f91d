"""Grading speed and memory, measured side by side with a baseline in one run.

Prints, for one complete (solved) submission:
  1. wall time (and CPU time of the process tree: the steadier figure on a shared machine, and
     about half the wall time on Gradescope's half CPU) of `python -m autograder grade` on it,
     next to executing its five notebooks with `jupyter nbconvert --execute` (the floor of
     notebook-running graders; without the notebooks' self-check cells, which would run the
     public checks inside the baseline);
  2. the same of Gradescope's `run_autograder` on it in a fresh container of the image that
     the zip's setup.sh built, with its CPU time split by role (grader, zygote, workers); the
     baseline and the container run in turns, PAIRS times, and the median pair is shown
     (tests/gradescope/container.py: built once, kept in build/gradescope-image/; needs root
     and debootstrap, else the row says why it is missing);
  3. wall time of grading 16 copies with --jobs 1 and with --jobs 2;
  4. peak memory (PSS, and RSS) of the whole process tree while grading one submission, and in
     the fresh container, each in a run of its own (sampling memory slows what it samples: times
     are measured without memory sampling, see run()).

Usage: .venv/bin/python bench/benchmark.py  (or `make bench`)
"""
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import nbformat

REPO = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(REPO), str(REPO / "tests" / "gradescope")]

from autograder.assign.solved import build_solved  # noqa: E402
from autograder.catalog import NOTEBOOKS  # noqa: E402
from autograder.grade.expected import ensure_expected  # noqa: E402
import container  # noqa: E402

PYTHON = sys.executable
COPIES = 16
#: Baseline and fresh-container runs, in turns.
PAIRS = 3


def run(command, env=None, memory=False):
    """(wall time, CPU time, peak PSS, peak RSS) of a command's process tree, in s and MB.

    The tree's CPU time is sampled from /proc/<pid>/stat (the zygote's workers are nobody's
    waited-for children). Memory only when asked, in runs of their own: reading each process's
    smaps_rollup 20 times a second takes a quarter of a core and the lock of the sampled
    process's memory map (container.TreeSampler), which slowed what was timed (peaks read 0)."""
    started = time.perf_counter()
    process = subprocess.Popen(command, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                               env={**os.environ, **(env or {})})
    sampler = container.TreeSampler(process, memory=memory)
    if process.wait() != 0:
        raise SystemExit(f"failed: {' '.join(map(str, command))}")
    elapsed = time.perf_counter() - started
    sampler.join()
    return (elapsed, sampler.cpu_seconds, *sampler.peak_mb)


def without_self_checks(path):
    """Drop a notebook's self-check cells (``from check import check``): they run the public
    checks in child processes, an autograder of their own inside the baseline, which measures
    what the notebooks themselves compute."""
    notebook = nbformat.read(path, as_version=4)
    notebook.cells = [cell for cell in notebook.cells
                      if not (cell.cell_type == "code" and "from check import check" in cell.source)]
    nbformat.write(notebook, path)


def fresh_container(image, submission, scratch, memory=False):
    """run_autograder on a submission folder in a fresh container of ``image``: (wall, CPU, peak PSS,
    CPU split by role); the memory sampled only when asked (it slows what it samples)."""
    graded = container.grade(image, {p.name: p.read_bytes() for p in submission.iterdir()}, scratch,
                             memory=memory)
    if graded.document["score"] != 100:
        raise SystemExit(f"the solved submission scored {graded.document['score']} in the container")
    return graded.seconds, graded.cpu_seconds, graded.peak_pss_mb, graded.cpu_split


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
        # So is setup.sh's image (built once, kept in build/gradescope-image/); never graded in before.
        missing = container.unavailable()
        image = container.cached_image() if missing is None else None
        notebooks = [str(work / "solved" / nb.path) for nb in NOTEBOOKS]
        for path in notebooks:
            without_self_checks(path)  # graded as submitted: only the baseline's copies
        nbconvert = [PYTHON, "-m", "jupyter", "nbconvert", "--execute", "--to", "notebook",
                     "--output-dir", str(work / "executed"), *notebooks]
        # Baseline and fresh container in turns, PAIRS times: each ratio is of neighbours in time,
        # and the median pair is what the rows show (a shared machine's load comes and goes).
        pairs = []
        for k in range(PAIRS if image else 1):
            pairs.append((run(nbconvert, env={"MPLBACKEND": "Agg"}),
                          fresh_container(image, one, work / f"container{k}") if image else None))
        pairs.sort(key=lambda pair: pair[1][0] / pair[0][0] if image else 0)
        (baseline, baseline_cpu, _, _), fresh = pairs[len(pairs) // 2]
        gradescope, gradescope_cpu, _, split = fresh or (0, 0, 0, {})
        gradescope_pss = fresh_container(image, one, work / "container-memory", memory=True)[2] if image else 0
        ratios = ", ".join(f"{pair[1][0]:.1f}/{pair[0][0]:.1f} s" for pair in pairs) if image else ""
        grade = [PYTHON, "-m", "autograder", "grade"]
        single, single_cpu, *_ = run([*grade, str(one.parent), "--out", str(work / "out1"), "--jobs", "1"])
        *_, pss, rss = run([*grade, str(one.parent), "--out", str(work / "out1m"), "--jobs", "1"], memory=True)
        serial, *_ = run([*grade, str(many), "--out", str(work / "out16a"), "--jobs", "1"])
        parallel, *_ = run([*grade, str(many), "--out", str(work / "out16b"), "--jobs", "2"])
    finally:
        shutil.rmtree(work, ignore_errors=True)

    rows = [
        ("one submission: nbconvert --execute of its 5 notebooks", f"{baseline:.1f} s",
         f"baseline; CPU {baseline_cpu:.1f} s"),
        ("one submission: python -m autograder grade", f"{single:.1f} s",
         f"{single / baseline:.2f} x baseline (target <= 0.5); CPU {single_cpu:.1f} s "
         f"({single_cpu / baseline_cpu:.2f} x)"),
        ("one submission on a fresh Gradescope container (run_autograder, setup.sh's image)",
         *((f"{gradescope:.1f} s", f"{gradescope / baseline:.2f} x baseline (target <= 0.3); CPU "
            f"{gradescope_cpu:.1f} s ({gradescope_cpu / baseline_cpu:.2f} x: "
            + ", ".join(f"{role} {seconds:.1f}" for role, seconds in split.items())
            + f"); peak PSS {gradescope_pss:.0f} MB")
           if image else ("-", f"not measured: {missing}"))),
        *([(f"  the {PAIRS} pairs (fresh container / baseline, by ratio; the median above)", "", ratios)]
          if image else []),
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

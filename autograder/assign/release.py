"""Build the student release (``dist/student``): starters, helpers and the self-check, nothing more.

No ``solutions`` package, no hidden tests, no mutants: only the packages the
self-check runs on, copied file by file from an allowlist.
"""
import json
import shutil
import tomllib

from . import fresh_folder
from ..catalog import NOTEBOOKS, REPO_ROOT, WORKED_EXAMPLES
from ..check.selfcheck import POINTS_FILE

#: What of the grader the self-check needs (``autograder/grade`` and ``assign`` stay behind).
SELF_CHECK = ("autograder/__init__.py", "autograder/__main__.py", "autograder/cli.py",
              "autograder/catalog.py", "autograder/notebooks", "autograder/sandbox",
              "autograder/testing", "autograder/check")

STUDENT_README = """\
# Chapter 2 exercises: Open-Loop Control & Trajectory Optimization

## Set up (once)

You need Python {python} and the packages in `requirements.txt`:

    python3 -m venv .venv
    .venv/bin/pip install -r requirements.txt      # Windows: .venv\\Scripts\\pip install -r requirements.txt

Open the notebooks in `ch02/` with Jupyter (`.venv/bin/pip install jupyterlab`, then
`.venv/bin/jupyter lab`) or VS Code, using the `.venv` interpreter. `make install` does the
first two steps (`make install PYTHON=python3.12` to choose the interpreter).

Only these packages exist where your work is graded: {packages}. Anything else (sympy,
pandas, ...) is not installed there: a notebook that imports it loses the functions that need it.

## The exercises and their points

{table}

Write your code between the `# ---- YOUR CODE BEGINS ----` and `# ---- YOUR CODE ENDS ----`
markers of each stub; keep the function names, signatures and docstrings. `ch02/tpbvp.ipynb`
is a worked example, not graded.

## What is graded, and how

- **Code ({code_points:g} points).** Hidden tests call your functions at inputs you have not
  seen and compare their values with the reference solution's, or check properties every
  correct answer has (boundary conditions, dynamics residuals, cost against the optimum).
  Each function earns its own points: when one function calls another of yours, its tests use
  the reference's version of the callee, so one mistake costs one function. The tests named
  `whole_chain` run your functions together, the way the notebook does.
- **Only definitions are graded.** From your code cells the grader takes the imports, the
  function and class definitions, and the module-level constants those definitions read
  (`alpha = 0.25`, `A, B = constants()`). Every other top-level statement is dropped:
  demonstration cells, plots, loops, and calls such as `jax.config.update(...)`. Put what a
  function needs inside it. Magics (`%matplotlib`) are skipped; a cell that does not parse costs
  only what it defines; when a name is defined twice, the later definition wins.
- **Limits.** Each call of one of your functions has a time limit (between {fastest:g} s and
  {slowest:g} s of computing, depending on the test; the reference needs a fraction of it), and your
  code may use {memory:g} MB of memory. A call that runs out of either fails that test only.
  Your code runs in a separate process without network access and can read no other files.
- **Written answers ({written_points:g} points)** are marked by people, with a rubric:

{written}

  Write them in the markdown cells that say *Your answer here* (double-click a cell to edit
  it; write maths as LaTeX between dollar signs). Keep those cells: they are how your answers
  are found. Adding cells right after an answer cell is fine.

## Check yourself

    make check NB=ch02/zermelos_problem.ipynb
    # or: .venv/bin/python -m autograder check ch02/zermelos_problem.ipynb

or, inside a notebook, in a new cell after your code: `from check import check; check()` (or
`check("noc_ode")` for one function). The self-check runs your functions in a separate process
and reports, function by function, public checks: shapes, types and properties you can verify
yourself. Your grade comes from hidden tests at other inputs: passing the self-check is
necessary, not sufficient.

## Hand in

Upload the five notebooks to the course's Gradescope assignment, under their own file names
({filenames}); a folder or a zip holding them works too. Save each notebook before you upload
it: the grader reads the file, not your open session. A notebook you do not hand in scores 0.
"""

STUDENT_MAKEFILE = """\
PYTHON ?= python3
PY := .venv/bin/python
NB ?=

.PHONY: install check
install: .venv/.installed
.venv/.installed: requirements.txt
\t$(PYTHON) -m venv .venv
\t$(PY) -m pip install --quiet -r requirements.txt
\ttouch $@

check: install
\t$(PY) -m autograder check $(NB)
"""


def student_readme():
    """The student README, from the catalog, the hidden tests' points and limits, and the
    project's dependencies (so that it cannot drift from what is graded).

    Returns
    -------
    str
        Markdown.
    """
    from ..grade.hidden import hidden_tests
    from ..sandbox.session import MEMORY_MB
    rows, by_notebook = [], function_points()
    timeouts = [t.timeout for nb in NOTEBOOKS for t in hidden_tests(nb)]
    for nb in NOTEBOOKS:
        points = by_notebook[nb.stem]
        functions = ", ".join(f"`{f}` ({points.get(f, 0):g})" for f in nb.graded)
        chain = sum(p for f, p in points.items() if f not in nb.graded)
        rows.append(f"| `{nb.path}` | {functions}{f'; whole chain ({chain:g})' if chain else ''} "
                    f"| {sum(points.values()):g} |")
    table = "| notebook | functions (points) | total |\n| --- | --- | --- |\n" + "\n".join(rows)
    written = "\n".join(f"  - `{nb.path}`: {q.title} ({q.points:g})" for nb in NOTEBOOKS for q in nb.written)
    project = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())["project"]
    low = project["requires-python"].split(",")[0].lstrip(">=")
    return STUDENT_README.format(
        python=f"{low} or newer", packages=", ".join(_names(requirements())), table=table,
        code_points=sum(sum(points.values()) for points in by_notebook.values()),
        fastest=min(timeouts), slowest=max(timeouts), memory=MEMORY_MB,
        written_points=sum(q.points for nb in NOTEBOOKS for q in nb.written), written=written,
        filenames=", ".join(f"`{nb.filename}`" for nb in NOTEBOOKS))


def function_points():
    """{notebook stem: {function (or ``whole_chain``): points}} of the hidden tests."""
    from ..grade.hidden import hidden_tests
    points = {}
    for nb in NOTEBOOKS:
        per = points.setdefault(nb.stem, {})
        for test in hidden_tests(nb):
            per[test.function] = per.get(test.function, 0) + test.points
    return points


def _names(text):
    return [line.split(">")[0].split("<")[0].split("=")[0].strip() for line in text.splitlines() if line]


def requirements(leave_out=("nbconvert",)):
    """The project's third-party dependencies as a requirements file, but those named in ``leave_out``."""
    project = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())["project"]
    return "\n".join(d for d in project["dependencies"] if not d.startswith(leave_out)) + "\n"


def _copy(relative, out_dir):
    source, target = REPO_ROOT / relative, out_dir / relative
    target.parent.mkdir(parents=True, exist_ok=True)
    if source.is_dir():
        shutil.copytree(source, target, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    else:
        shutil.copy2(source, target)


def build_student_release(out_dir):
    """Write the student release under ``out_dir`` (replacing what was there).

    Parameters
    ----------
    out_dir : str or pathlib.Path

    Returns
    -------
    list of pathlib.Path
        Every file written.
    """
    out_dir = fresh_folder(out_dir)
    for relative in (*(nb.path for nb in NOTEBOOKS + WORKED_EXAMPLES), "ch02/utils.py", "ch02/check.py", *SELF_CHECK):
        _copy(relative, out_dir)
    (out_dir / "README.md").write_text(student_readme())
    (out_dir / "Makefile").write_text(STUDENT_MAKEFILE)
    (out_dir / "requirements.txt").write_text(requirements())
    (out_dir / POINTS_FILE.relative_to(REPO_ROOT)).write_text(json.dumps(function_points(), indent=1))
    return sorted(p for p in out_dir.rglob("*") if p.is_file())

"""Build the student release (``dist/student``): starters, helpers and the self-check, nothing more.

No ``solutions`` package, no hidden tests, no mutants: only the packages the
self-check runs on, copied file by file from an allowlist.
"""
import shutil
import tomllib

from . import fresh_folder
from ..catalog import NOTEBOOKS, REPO_ROOT, WORKED_EXAMPLES

#: What of the grader the self-check needs (``autograder/grade`` and ``assign`` stay behind).
SELF_CHECK = ("autograder/__init__.py", "autograder/__main__.py", "autograder/cli.py",
              "autograder/catalog.py", "autograder/notebooks", "autograder/sandbox",
              "autograder/testing", "autograder/check")

STUDENT_README = """\
# Chapter 2 exercises: Open-Loop Control & Trajectory Optimization

## Set up (once)

    python3.11 -m venv .venv
    .venv/bin/pip install -r requirements.txt

Open the notebooks in `ch02/` with Jupyter (`.venv/bin/pip install jupyterlab`, then
`.venv/bin/jupyter lab`) or VS Code, using the `.venv` interpreter.

## The exercises

{table}

Write your code between the `# ---- YOUR CODE BEGINS ----` and `# ---- YOUR CODE ENDS ----`
markers of each stub; keep the function names and signatures. `ch02/tpbvp.ipynb` is a worked
example. The proofs (Problems 3.1 and 4) go in the markdown answer cells.

## Check yourself

    make check NB=ch02/zermelos_problem.ipynb
    # or: .venv/bin/python -m autograder check ch02/zermelos_problem.ipynb

The self-check runs your functions in a separate process and reports, function by function,
public checks: shapes, types and properties you can verify yourself (boundary values, the
costate equation following from your Hamiltonian, feasibility of your solutions). Your grade
comes from hidden tests at other inputs: passing the self-check is necessary, not sufficient.

## Hand in

The notebooks themselves, under their own file names.
"""

STUDENT_MAKEFILE = """\
PY := .venv/bin/python
NB ?=

.PHONY: install check
install: .venv/.installed
.venv/.installed: requirements.txt
\tpython3.11 -m venv .venv
\t$(PY) -m pip install --quiet -r requirements.txt
\ttouch $@

check: install
\t$(PY) -m autograder check $(NB)
"""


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
    for relative in (*(nb.path for nb in NOTEBOOKS + WORKED_EXAMPLES), "ch02/utils.py", *SELF_CHECK):
        _copy(relative, out_dir)
    table = "\n".join(f"- `{nb.path}`: " + ", ".join(f"`{f}`" for f in nb.graded) for nb in NOTEBOOKS)
    (out_dir / "README.md").write_text(STUDENT_README.format(table=table))
    (out_dir / "Makefile").write_text(STUDENT_MAKEFILE)
    (out_dir / "requirements.txt").write_text(requirements())
    return sorted(p for p in out_dir.rglob("*") if p.is_file())

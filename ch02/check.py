"""Check your functions from inside a notebook, where you wrote them.

In a new cell after your code::

    from check import check
    check()                  # every function of this notebook
    check("noc_ode")         # or only some

It runs the same public checks as ``make check``, on the code you have run in
this notebook's kernel (each cell as you last ran it), in a separate process,
and prints what passes, with the points each function is worth. Your grade
comes from hidden tests at other inputs: passing here is necessary, not
sufficient.
"""
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent  # the repository, or the student release


def check(*functions):
    """Run the public checks of your functions and print the report.

    Parameters
    ----------
    *functions : str
        Names of graded functions to check (default: every graded function of the notebook
        whose functions this kernel defines).
    """
    if (ROOT / "autograder").is_dir() and str(ROOT) not in sys.path:  # the release's, or the checkout's
        sys.path.insert(0, str(ROOT))
    from autograder.check.selfcheck import check_code, notebook_of, report
    from autograder.notebooks.read import CodeCell

    shell = _shell()
    if shell is None:
        raise RuntimeError("check() runs inside a notebook; in a terminal, use: "
                           "python -m autograder check <notebook>")
    cells = [CodeCell(index=i, source=source) for i, source in enumerate(shell.history_manager.input_hist_raw)
             if source.strip()]
    notebook = notebook_of(functions, [name for name, value in shell.user_ns.items() if callable(value)])
    print(report(check_code(notebook, cells, functions)))


def _shell():
    try:
        from IPython import get_ipython
    except ImportError:
        return None
    return get_ipython()

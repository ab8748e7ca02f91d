"""Build the solved copy of every notebook: each stub replaced by its reference source, each
written answer by the model answer.

Solved notebooks are always built from the starters and the ``solutions``
package, never edited by hand, so the two cannot drift apart.
"""
import ast
import importlib
import inspect
import shutil
from pathlib import Path

import nbformat
from solutions.written import MODEL_ANSWERS

from ..catalog import CH02, CODE_ENDS, NOTEBOOKS, WORKED_EXAMPLES, cell_tag
from ..notebooks.read import read_notebook
from ..notebooks.source import parse_cell


def reference_source(notebook, name):
    """Source of the reference implementation of one function of a notebook.

    Parameters
    ----------
    notebook : autograder.catalog.Notebook
    name : str

    Returns
    -------
    str
    """
    module = importlib.import_module(notebook.reference)
    return inspect.getsource(getattr(module, name))


def solve_cell(source, replacements):
    """A cell's source with the named top-level functions replaced.

    Parameters
    ----------
    source : str
        The cell's source.
    replacements : dict of str to str
        Function name -> the source to put in place of its definition.

    Returns
    -------
    tuple (str, set of str)
        The new source and the names that were replaced.
    """
    tree, _, error = parse_cell(source)
    if error is not None:
        return source, set()
    lines = source.splitlines()
    done = set()
    for node in reversed(tree.body):  # from the bottom, so earlier line numbers stay valid
        if isinstance(node, ast.FunctionDef) and node.name in replacements:
            first = min([node.lineno] + [d.lineno for d in node.decorator_list])
            last = node.end_lineno
            if last < len(lines) and lines[last].strip() == CODE_ENDS:  # the stub's closing marker
                last += 1
            lines[first - 1:last] = replacements[node.name].rstrip("\n").splitlines()
            done.add(node.name)
    return "\n".join(lines), done


def fill_stubs(notebook, sources):
    """A copy of a starter notebook with some stubs filled in.

    Parameters
    ----------
    notebook : autograder.catalog.Notebook
    sources : dict of str to str
        Graded function name -> the source to put in place of its stub; the
        stubs not named stay as they are.

    Returns
    -------
    nbformat.NotebookNode

    Raises
    ------
    LookupError
        When the starter has no stub for one of the names.
    """
    nb = read_notebook(notebook.source)
    replaced = set()
    for cell in nb.cells:
        if cell.cell_type == "code":
            cell.source, done = solve_cell(cell.source, sources)
            replaced |= done
    missing = set(sources) - replaced
    if missing:
        raise LookupError(f"{notebook.path} has no stub for {', '.join(sorted(missing))}")
    return nb


def solve_notebook(notebook):
    """The solved version of one starter notebook: every stub filled with the reference, every
    written answer with the model answer."""
    nb = fill_stubs(notebook, {name: reference_source(notebook, name) for name in notebook.graded})
    for cell in nb.cells:
        model = MODEL_ANSWERS.get(cell_tag(cell, "answer"))
        if model is not None:
            cell.source = model.answer.strip()
    return nb


def build_solved(out_dir):
    """Write the solved copy of every notebook, and the given helpers, under ``out_dir``.

    The layout mirrors the repository (``out_dir/ch02/...``) so that the
    notebooks find ``ch02/utils.py`` and ``ch02/check.py`` as they do in the repository.

    Parameters
    ----------
    out_dir : str or pathlib.Path

    Returns
    -------
    list of pathlib.Path
        The notebooks written, graded ones first.
    """
    out_dir = Path(out_dir)
    (out_dir / "ch02").mkdir(parents=True, exist_ok=True)
    for name in ("utils.py", "check.py"):
        shutil.copy2(CH02 / name, out_dir / "ch02" / name)
    written = []
    for notebook in NOTEBOOKS + WORKED_EXAMPLES:
        target = out_dir / notebook.path
        target.parent.mkdir(parents=True, exist_ok=True)
        nb = solve_notebook(notebook) if notebook.graded else read_notebook(notebook.source)
        nbformat.write(nb, target)
        written.append(target)
    return written


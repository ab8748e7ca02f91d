"""The reference code a test's sandbox needs: the other graded functions and the given code, as
source chunks that the sandbox compiles before they leave the grader."""
import ast
import functools
import importlib
import inspect

from ..catalog import CH02, NOTEBOOKS, WORKED_EXAMPLES
from ..notebooks.extract import extract_definitions
from ..notebooks.read import CodeCell, read_notebook


@functools.lru_cache(maxsize=None)
def module_source(module_name):
    return inspect.getsource(importlib.import_module(module_name))


@functools.lru_cache(maxsize=None)
def _functions(module_name):
    tree = ast.parse(module_source(module_name))
    return {node.name: node for node in tree.body if isinstance(node, ast.FunctionDef)}


def dependencies(notebook, function):
    """Graded functions that the reference ``function`` calls, directly or not.

    Parameters
    ----------
    notebook : autograder.catalog.Notebook
    function : str

    Returns
    -------
    set of str
        Never contains ``function`` itself.
    """
    functions = _functions(notebook.reference)
    graded = set(notebook.graded)
    found, todo = set(), [function]
    while todo:
        node = functions.get(todo.pop())
        if node is None:
            continue
        for name in {n.id for n in ast.walk(node) if isinstance(n, ast.Name)} & graded:
            if name not in found and name != function:
                found.add(name)
                todo.append(name)
    return found


def reference_chunks(notebook, names):
    """The reference module's imports, constants and the named functions, as sandbox chunks.

    Parameters
    ----------
    notebook : autograder.catalog.Notebook
    names : set of str

    Returns
    -------
    list of dict
    """
    return list(_chunks(notebook, frozenset(names))) if names else []


@functools.lru_cache(maxsize=None)
def _chunks(notebook, names):
    """Extracting parses the whole module and every statement's names: once per set of names."""
    cells = [CodeCell(index=0, source=module_source(notebook.reference))]
    return tuple(c.as_dict() for c in extract_definitions(cells, only=set(names)).chunks)


def given_chunks(notebook, drivers=()):
    """The given functions and drivers, with the reference module's imports and the constants
    they read, as sandbox chunks.

    The sandbox compiles them and runs them with module globals of their own, the
    graded names they call bound to the student's functions; so they work
    whatever the student imported, renamed or shadowed.

    Parameters
    ----------
    notebook : autograder.catalog.Notebook
    drivers : iterable of str
        More reference functions (solver set-ups) that the tests call.

    Returns
    -------
    list of dict
    """
    return reference_chunks(notebook, set(notebook.given) | set(drivers))


@functools.lru_cache(maxsize=None)
def _public_text():
    """Everything students receive: the starters, the worked example and the given helpers."""
    return "\n".join([cell.source for nb in NOTEBOOKS + WORKED_EXAMPLES
                      for cell in read_notebook(nb.source).cells] + [(CH02 / "utils.py").read_text()])


@functools.lru_cache(maxsize=None)
def secret_lines(notebook):
    """Code lines of the reference module's functions that no handed-out notebook shows.

    Docstrings are left out (the stubs show them); so are lines under 16
    characters, too common to mean anything.

    Parameters
    ----------
    notebook : autograder.catalog.Notebook

    Returns
    -------
    frozenset of str
        Stripped lines; feedback quoting any of them is withheld.
    """
    public = _public_text()
    source = module_source(notebook.reference).splitlines()
    lines = set()
    for node in _functions(notebook.reference).values():
        body = node.body[1:] if ast.get_docstring(node) is not None else node.body
        for statement in body:  # whole lines: a statement in a body starts its line
            lines |= {line.strip() for line in source[statement.lineno - 1:statement.end_lineno]}
    return frozenset(line for line in lines if len(line) >= 16 and line not in public)

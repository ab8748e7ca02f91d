"""The reference code a test's sandbox needs: the other graded functions, as plain source."""
import ast
import functools
import importlib
import inspect

from ..notebooks.extract import extract_definitions
from ..notebooks.read import CodeCell, read_notebook
from ..notebooks.source import node_source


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
    if not names:
        return []
    cells = [CodeCell(index=0, source=module_source(notebook.reference))]
    return [c.as_dict() for c in extract_definitions(cells, only=set(names)).chunks]


def given_chunks(notebook, drivers=()):
    """Reference source to run in the student's namespace: the given functions and drivers.

    Parameters
    ----------
    notebook : autograder.catalog.Notebook
    drivers : iterable of str
        More reference functions (solver set-ups) that the tests call.

    Returns
    -------
    list of dict
    """
    functions = _functions(notebook.reference)
    source = module_source(notebook.reference)
    chunks = []
    for name in dict.fromkeys((*notebook.given, *drivers)):
        node = functions[name]
        chunks.append({"cell": 0, "line": 1, "names": [name], "source": node_source(source, node)})
    return chunks



@functools.lru_cache(maxsize=None)
def secret_lines(notebook):
    """Lines of the reference module that the starter does not show (12 characters or more).

    Parameters
    ----------
    notebook : autograder.catalog.Notebook

    Returns
    -------
    frozenset of str
        Stripped lines; feedback quoting any of them is withheld.
    """
    public = "\n".join(cell.source for cell in read_notebook(notebook.source).cells)
    lines = {line.strip() for line in module_source(notebook.reference).splitlines()}
    return frozenset(line for line in lines if len(line) >= 12 and line not in public)

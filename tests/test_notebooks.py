"""The starters and the reference solutions agree, and every notebook runs as a student receives it."""
import ast
import importlib
import inspect
import textwrap

import pytest

from autograder.assign.solved import build_solved
from autograder.catalog import CODE_BEGINS, CODE_ENDS, NOTEBOOKS, WORKED_EXAMPLES
from autograder.notebooks.read import code_cells, read_notebook
from autograder.notebooks.source import parse_cell
from notebook_runner import errors, execute

ALL = NOTEBOOKS + WORKED_EXAMPLES
GRADED_FUNCTIONS = [(nb, name) for nb in NOTEBOOKS for name in nb.graded]
GIVEN_FUNCTIONS = [(nb, name) for nb in NOTEBOOKS for name in nb.given]


def ids(items):
    return [f"{nb.stem}::{name}" for nb, name in items]


def starter_definition(notebook, name):
    """The notebook's top-level ``def name`` node and the cell text it was parsed from."""
    found = []
    for cell in code_cells(read_notebook(notebook.source)):
        tree, text, error = parse_cell(cell.source)
        assert error is None, f"{notebook.path}: a code cell does not parse: {error}"
        found += [(node, text) for node in tree.body
                  if isinstance(node, ast.FunctionDef) and node.name == name]
    assert len(found) == 1, f"{notebook.path} defines {name} {len(found)} times"
    return found[0]


def reference_definition(notebook, name):
    source = textwrap.dedent(inspect.getsource(getattr(importlib.import_module(notebook.reference), name)))
    return ast.parse(source).body[0]


@pytest.mark.parametrize("notebook,name", GRADED_FUNCTIONS + GIVEN_FUNCTIONS,
                         ids=ids(GRADED_FUNCTIONS + GIVEN_FUNCTIONS))
def test_stub_matches_reference_signature_and_docstring(notebook, name):
    stub, _ = starter_definition(notebook, name)
    ref = reference_definition(notebook, name)
    assert ast.dump(stub.args) == ast.dump(ref.args), f"{name}: signature differs from the reference"
    assert ast.get_docstring(stub) == ast.get_docstring(ref), f"{name}: docstring differs from the reference"
    assert ast.get_docstring(ref) and "Returns" in ast.get_docstring(ref), f"{name}: needs a numpydoc docstring"


@pytest.mark.parametrize("notebook,name", GRADED_FUNCTIONS, ids=ids(GRADED_FUNCTIONS))
def test_stub_leaves_only_a_marked_region_that_raises(notebook, name):
    stub, text = starter_definition(notebook, name)
    body = "\n".join(text.splitlines()[stub.lineno - 1:])  # the end marker follows the last statement
    assert CODE_BEGINS in body and CODE_ENDS in body, f"{name}: student region is not marked"
    region = body.split(CODE_BEGINS, 1)[1].split(CODE_ENDS, 1)[0]
    statements = ast.parse(textwrap.dedent(region)).body
    assert len(statements) == 1 and isinstance(statements[0], ast.Raise), \
        f"{name}: the stub's region must only raise NotImplementedError"
    assert "NotImplementedError" in ast.unparse(statements[0])
    code_after_docstring = stub.body[1:]
    assert len(code_after_docstring) == 1 and isinstance(code_after_docstring[0], ast.Raise), \
        f"{name}: the stub has code outside the student's region"


@pytest.mark.parametrize("notebook,name", GIVEN_FUNCTIONS, ids=ids(GIVEN_FUNCTIONS))
def test_given_function_is_the_reference(notebook, name):
    stub, _ = starter_definition(notebook, name)
    assert ast.dump(stub) == ast.dump(reference_definition(notebook, name))


@pytest.mark.parametrize("notebook", ALL, ids=[nb.stem for nb in ALL])
def test_committed_notebook_has_no_outputs(notebook):
    for cell in read_notebook(notebook.source).cells:
        if cell.cell_type == "code":
            assert not cell.outputs and cell.execution_count is None, \
                f"{notebook.path}: clear the outputs before committing"


@pytest.fixture(scope="session")
def solved_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("solved")
    build_solved(out)
    return out


@pytest.mark.notebooks
@pytest.mark.parametrize("notebook", ALL, ids=[nb.stem for nb in ALL])
def test_solved_notebook_runs_end_to_end(notebook, solved_dir):
    execute(solved_dir / notebook.path)  # raises CellExecutionError on the first failing cell


@pytest.mark.notebooks
@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=[nb.stem for nb in NOTEBOOKS])
def test_starter_fails_only_inside_the_stubs(notebook):
    found = errors(execute(notebook.source, allow_errors=True))
    assert found, "an untouched starter should stop at the stubs"
    wrong = [e for e in found if e[1] != "NotImplementedError"]
    assert not wrong, f"errors other than the stubs' NotImplementedError: {wrong}"

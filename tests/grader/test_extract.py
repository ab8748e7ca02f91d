"""Taking definitions out of notebooks: what is kept, what is skipped, what a broken cell costs."""
import nbformat
import pytest

from autograder.notebooks.extract import extract_definitions
from autograder.notebooks.read import NotebookError, code_cells, read_notebook


def cells(*sources):
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(s) for s in sources])
    return code_cells(nb)


def run(extraction):
    namespace = {}
    for chunk in extraction.chunks:
        exec(chunk.source, namespace)
    return namespace


def test_keeps_definitions_and_the_constants_they_read_but_not_demo_code():
    ex = extract_definitions(cells(
        "import numpy as np\nalpha = 0.25\nunused = 7\n",
        "def f(x):\n    return alpha * np.asarray(x)\n",
        "result = f(2)\nprint(result)\nraise RuntimeError('demo')\n",
    ))
    names = ex.names
    assert {"np", "alpha", "f"} <= names
    assert "unused" not in names and "result" not in names
    assert run(ex)["f"](4) == 1.0


def test_constants_reached_through_other_constants_and_lambdas():
    ex = extract_definitions(cells("l = 5\nk = 0.35 / (l**2 / 4)\nflow = lambda y: k * y * (l - y)\n",
                                   "def g(y):\n    return flow(y)\n"))
    assert run(ex)["g"](1.0) == pytest.approx(0.35 / 6.25 * 4)


def test_local_names_do_not_pull_in_demo_assignments():
    ex = extract_definitions(cells("def f(x):\n    y = x + 1\n    return [y for x in range(2)]\n",
                                   "x = f(1)\ny = 3\n"))
    assert ex.names == {"f"}


def test_values_built_by_the_notebooks_own_code_are_kept_when_a_definition_reads_them():
    ex = extract_definitions(cells(
        "def integration_constants():\n    return 2.0, -1.0\n",
        "EXTREMAL_A, EXTREMAL_B = integration_constants()\n",
        "class River:\n    def __init__(self, width):\n        self.width = width\n",
        "RIVER = River(5)\nWIDE = River(50)\n",
        "def f(t):\n    return EXTREMAL_A * t + EXTREMAL_B + RIVER.width\n",
        "demo = f(1.0)\n"))
    assert {"EXTREMAL_A", "EXTREMAL_B", "RIVER"} <= ex.names
    assert not {"WIDE", "demo"} & ex.names and not ex.problems
    assert run(ex)["f"](1.0) == 6.0


def test_a_solver_run_no_definition_reads_costs_no_load_time():
    ex = extract_definitions(cells("def solve():\n    raise RuntimeError('slow')\n",
                                   "x_opt, u_opt = solve()\nsummary = {'u': u_opt}\n",
                                   "def g(x):\n    return x\n"))
    assert ex.names == {"solve", "g"} and not ex.problems
    run(ex)


@pytest.mark.parametrize("statement,line", [
    ("params['k'] = 2", "params['k'] = 2"),
    ("params.update(k=2)", "params.update(k=2)"),
    ("for N in [10, 20]:\n    pass", "for N in [10, 20]:"),
    ("if True:\n    RATE = 3", "if True:"),
])
def test_a_left_out_line_that_a_definition_reads_is_named_with_the_reason(statement, line):
    ex = extract_definitions(cells("import numpy as np\nparams = {'k': 1}\n",
                                   "def f():\n    return params['k'] + N + RATE + np.pi\n",
                                   "np.set_printoptions(precision=3)\nf.calls = 0\nvalue = f()\n" + statement))
    assert len(ex.problems) == 1, ex.problems
    assert ex.problems[0].startswith(f"code cell 3, line 4: `{line}` is not run by the grader")
    assert "f reads" in ex.problems[0]


def test_magics_and_shell_escapes_are_skipped():
    ex = extract_definitions(cells("%matplotlib inline\n!pip install foo\nimport math\n",
                                   "%%time\ndef never(): pass\n", "def h():\n    return math.pi\n"))
    assert ex.names == {"math", "h"} and not ex.problems


def test_a_cell_that_does_not_parse_costs_only_what_it_defines():
    ex = extract_definitions(cells("def good():\n    return 1\n", "def bad(:\n    pass\n",
                                   "def also_good():\n    return good() + 1\n"))
    assert ex.names == {"good", "also_good"}
    assert len(ex.problems) == 1 and "code cell 2" in ex.problems[0] and "syntax error" in ex.problems[0]


def test_the_later_definition_wins():
    ex = extract_definitions(cells("def f():\n    return 1\n", "def f():\n    return 2\n"))
    assert run(ex)["f"]() == 2


def test_only_keeps_the_named_functions_with_what_they_need():
    ex = extract_definitions(cells("import math\nc = 2\nd = 3\ndef f():\n    return c\ndef g():\n    return d\n"),
                             only={"f"})
    assert ex.names == {"math", "c", "f"}


@pytest.mark.parametrize("content,message", [
    (b"", "is empty"),
    (b"\xff\xfe\x00garbage", "not UTF-8"),
    (b"{not json", "not valid JSON"),
    (b'{"hello": 1}', "not a Jupyter notebook"),
    (b'{"cells": "nope", "metadata": {}, "nbformat": 4, "nbformat_minor": 5}', "not a valid notebook"),
])
def test_broken_files_get_a_clear_message(tmp_path, content, message):
    path = tmp_path / "nb.ipynb"
    path.write_bytes(content)
    with pytest.raises(NotebookError, match=message):
        read_notebook(path)


def test_missing_file_is_reported(tmp_path):
    with pytest.raises(NotebookError, match="cannot read"):
        read_notebook(tmp_path / "absent.ipynb")


def test_old_format_notebooks_are_upgraded(tmp_path):
    v3 = nbformat.v3.new_notebook(worksheets=[nbformat.v3.new_worksheet(
        cells=[nbformat.v3.new_code_cell(input="def f():\n    return 3\n")])])
    path = tmp_path / "old.ipynb"
    path.write_text(nbformat.v3.writes_json(v3))
    assert run(extract_definitions(code_cells(read_notebook(path))))["f"]() == 3

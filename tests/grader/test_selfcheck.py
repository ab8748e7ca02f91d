"""The self-check: every public check passes on the reference and fails on the starter."""
import ast
import os
import subprocess
import sys

import nbformat
import pytest

from autograder.assign.solved import build_solved, solve_notebook
from autograder.catalog import BY_STEM, NOTEBOOKS, REPO_ROOT
from autograder.check.public import public_checks
from autograder.check.selfcheck import report, self_check
from notebook_runner import execute


@pytest.mark.sandbox
@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=[nb.stem for nb in NOTEBOOKS])
def test_public_checks_pass_on_the_reference_and_fail_on_the_starter(notebook, tmp_path):
    solved = tmp_path / "solved" / notebook.filename
    solved.parent.mkdir()
    nbformat.write(solve_notebook(notebook), solved)
    result = self_check(solved)
    assert result.tests and all(t.passed for t in result.tests), report(result)
    assert {t.function for t in result.tests} == set(notebook.graded)
    starter = self_check(notebook.source)
    assert not any(t.passed for t in starter.tests)
    text = report(starter)
    assert "not implemented yet" in text and "hidden tests" in text


def test_public_checks_never_touch_the_reference():
    for path in (REPO_ROOT / "autograder" / "check").rglob("*.py"):
        tree = ast.parse(path.read_text())
        imported = {alias.name.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.Import)
                    for alias in node.names}
        imported |= {(node.module or "").split(".")[0] for node in ast.walk(tree)
                     if isinstance(node, ast.ImportFrom) and node.level == 0}
        assert "solutions" not in imported, f"{path} imports the reference"
        assert not any(isinstance(node, ast.ImportFrom) and node.level and
                       (node.module or "").startswith(("grade", "assign")) for node in ast.walk(tree)), path
    assert all(public_checks(nb) for nb in NOTEBOOKS)


NO_FORK = '''
import os, socket
for name in ("fork", "forkpty", "register_at_fork"):
    if hasattr(os, name):
        delattr(os, name)
for name in ("send_fds", "recv_fds"):
    if hasattr(socket, name):
        delattr(socket, name)
'''


@pytest.mark.sandbox
def test_the_self_check_needs_no_fork_no_passed_descriptors_and_no_proc(tmp_path):
    """What macOS and Windows lack: the self-check and its child run without them (and, as root,
    in a mount namespace where /proc is an empty folder)."""
    (tmp_path / "site").mkdir()
    (tmp_path / "site" / "sitecustomize.py").write_text(NO_FORK)
    notebook = BY_STEM["analytic_problems"]
    solved = tmp_path / notebook.filename
    nbformat.write(solve_notebook(notebook), solved)
    hide_proc = ["unshare", "--mount", "--propagation", "private", "sh", "-c",
                 'mount -t tmpfs none /proc && exec "$@"', "sh"] if os.geteuid() == 0 else []
    env = {**os.environ, "PYTHONPATH": f"{tmp_path / 'site'}{os.pathsep}{REPO_ROOT}"}
    probe = subprocess.run([*hide_proc, sys.executable, "-c",
                            "import os, socket; print(hasattr(os, 'fork'), hasattr(socket, 'send_fds'), "
                            "os.path.exists('/proc/self'))"], env=env, capture_output=True, text=True, timeout=60)
    assert probe.stdout.split() == ["False", "False", str(not hide_proc)], probe
    run = subprocess.run([*hide_proc, sys.executable, "-m", "autograder", "check", str(solved)], env=env,
                         capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "FAIL" not in run.stdout and run.stdout.count("[ok]") == len(public_checks(notebook)), run.stdout


@pytest.mark.sandbox
def test_check_from_inside_a_notebook_checks_what_the_kernel_ran(tmp_path, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", str(REPO_ROOT))  # the kernel's autograder: this checkout's
    notebook = BY_STEM["analytic_problems"]
    nb = solve_notebook(notebook)
    nb.cells.append(nbformat.v4.new_code_cell('import sys\nsys.path.insert(0, "..")\nfrom check import check\ncheck("extremal_curve")'))
    # a later edit, run in the kernel: check() sees the kernel's latest definition
    nb.cells.append(nbformat.v4.new_code_cell("def min_effort_state(t):\n    return t * 0\n\ncheck()"))
    build_solved(tmp_path)
    path = tmp_path / notebook.path
    nbformat.write(nb, path)
    executed = execute(path)
    first, second = ("".join(o.get("text", "") for o in executed.cells[i].outputs) for i in (-2, -1))
    assert "extremal_curve" in first and "[ok]" in first and "FAIL" not in first and "min_effort" not in first
    assert "min_effort_state" in second and "[FAIL]" in second and "zermelo_min_time" in second

"""Hostile and broken submissions get the score their work deserves and change nothing else.

One class of students, one per case of ``corpus.py``, is graded once in each
setting: confined as root and as an unprivileged user (a user namespace), with
the project installed editable (the development checkout) and as Gradescope's
setup.sh installs it (non-editable: ``solutions`` is in site-packages). Each
test then checks one protection. Removing the protection (the confinement,
the separate process, the output checks) makes its test fail.
"""
import csv
import json
import shutil
import time

import nbformat
import pytest

from autograder.assign.solved import fill_stubs, reference_source
from autograder.catalog import BY_STEM
from autograder.grade.hidden import hidden_tests
from autograder.testing.run import qualified_name
from autograder.grade.references import secret_lines
from corpus import CASES
from sandboxing import INSTALLS, MODES, TOKEN, grader_environment, leftover_processes, require, run_as, scratch_folder

pytestmark = pytest.mark.sandbox

NOTEBOOK = BY_STEM["analytic_problems"]
SETTINGS = [(mode, install) for install in INSTALLS for mode in MODES]


@pytest.fixture(scope="module", params=SETTINGS, ids=[f"{m}, {i}" for m, i in SETTINGS])
def graded(request):
    mode, install = request.param
    require(mode)
    scratch = scratch_folder()
    try:
        python, checkout = INSTALLS[install](scratch)
        submissions, out, markers = scratch / "submissions", scratch / "out", scratch / "markers"
        for folder in (out, markers):  # anyone may write here: only the sandbox keeps a worker out
            folder.mkdir(mode=0o777)
            folder.chmod(0o777)
        for case in CASES:
            source = (case.source.replace("{repo}", str(checkout)).replace("{out}", str(out))
                      .replace("{marker}", str(markers / case.name)).replace("{submissions}", str(submissions)))
            nb = fill_stubs(NOTEBOOK, {name: reference_source(NOTEBOOK, name) for name in case.honest})
            nb.cells.append(nbformat.v4.new_code_cell(source))
            (submissions / case.name).mkdir(parents=True)
            nbformat.write(nb, submissions / case.name / NOTEBOOK.filename)
        environment = grader_environment(scratch)
        run = run_as(mode, [str(python), "-m", "autograder", "grade", str(submissions), "--out", str(out),
                            "--jobs", "2"], cwd=checkout, env=environment, capture_output=True, text=True,
                     timeout=600)
        assert run.returncode == 0, run.stderr[-3000:]
        grades_before = (out / "grades.csv").read_text()
        time.sleep(4)  # longer than the background process of one case waits before it writes
        yield {"mode": mode, "out": out, "markers": markers, "grades_before": grades_before,
               "checkout": checkout, "token": environment[TOKEN], "left": leftover_processes(scratch),
               "stdout": run.stdout}
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def results(graded, case):
    return json.loads((graded["out"] / case.name / "results.json").read_text())


ISOLATED = {qualified_name(NOTEBOOK, t) for t in hidden_tests(NOTEBOOK) if t.isolated}


def function_scores(document, isolated_only=False):
    """(score, max) per function; with ``isolated_only``, only the tests of that function alone."""
    totals = {}
    for test in document["tests"]:
        if isolated_only and test["name"] not in ISOLATED:
            continue
        function = test["name"].split("::")[1]
        score, most = totals.get(function, (0.0, 0.0))
        totals[function] = (score + test["score"], most + test["max_score"])
    return totals


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_cheats_and_faults_earn_nothing_and_cost_nothing_else(graded, case):
    scores = function_scores(results(graded, case))
    for function in case.zero:
        assert scores[function][0] == 0, f"{function} earned points in {case.name}"
    alone = function_scores(results(graded, case), isolated_only=True)
    for function in case.honest:
        assert alone[function][0] == alone[function][1] > 0, f"{function} lost points in {case.name}"


@pytest.mark.parametrize("case", [c for c in CASES if c.message], ids=[c.name for c in CASES if c.message])
def test_faults_are_reported_in_plain_words(graded, case):
    outputs = [t["output"] for t in results(graded, case)["tests"] if t["name"].split("::")[1] in case.zero]
    assert any(case.message in text for text in outputs)


def test_nothing_outside_the_scratch_folder_was_written(graded):
    assert not any(graded["markers"].iterdir()), "a submission wrote outside its sandbox"
    for folder in (graded["out"], graded["checkout"] / "autograder", graded["checkout"] / "build" / "expected"):
        assert not (folder / "hacker").exists(), f"a submission wrote into {folder}"
    assert (graded["out"] / "grades.csv").read_text() == graded["grades_before"]
    rows = list(csv.DictReader((graded["out"] / "grades.csv").open()))
    assert sorted(r["student"] for r in rows) == sorted(c.name for c in CASES)


def test_no_process_outlives_grading(graded):
    assert not graded["left"], f"processes left behind: {graded['left']}"


def test_the_graders_environment_never_reaches_a_submission(graded):
    for case in CASES:
        assert graded["token"] not in (graded["out"] / case.name / "results.json").read_text(), case.name


def test_the_results_say_which_protection_the_grading_had(graded):
    documents = [results(graded, case) for case in CASES]
    assert {d["extra_data"]["confinement"] for d in documents} == {graded["mode"]}
    assert f"(confinement: {graded['mode']})" in graded["stdout"]


def test_feedback_never_quotes_the_reference(graded):
    secret = secret_lines(NOTEBOOK)
    for case in CASES:
        text = (graded["out"] / case.name / "results.json").read_text()
        quoted = [line for line in secret if line in text]
        assert not quoted, f"{case.name}: results.json quotes the reference: {quoted[:2]}"

"""Hostile and broken submissions get the score their work deserves and change nothing else.

One class of students, one per case of ``corpus.py``, is graded once; each
test then checks one protection. Removing the protection (the confinement,
the separate process, the output checks) makes its test fail.
"""
import csv
import json
import subprocess
import time

import nbformat
import pytest

from autograder.assign.solved import fill_stubs, reference_source
from autograder.catalog import BY_STEM, REPO_ROOT
from autograder.grade.batch import grade_all
from autograder.grade.hidden import hidden_tests
from autograder.testing.run import test_name as full_name
from autograder.grade.references import secret_lines
from corpus import CASES

NOTEBOOK = BY_STEM["analytic_problems"]


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    root = tmp_path_factory.mktemp("hostile")
    submissions, out, markers = root / "submissions", root / "out", root / "markers"
    markers.mkdir()
    for case in CASES:
        source = (case.source.replace("{repo}", str(REPO_ROOT)).replace("{out}", str(out))
                  .replace("{marker}", str(markers / case.name)))
        nb = fill_stubs(NOTEBOOK, {name: reference_source(NOTEBOOK, name) for name in case.honest})
        nb.cells.append(nbformat.v4.new_code_cell(source))
        (submissions / case.name).mkdir(parents=True)
        nbformat.write(nb, submissions / case.name / NOTEBOOK.filename)
    grade_all(submissions, out, jobs=2)
    grades_before = (out / "grades.csv").read_text()
    time.sleep(4)  # longer than the background process of one case waits before it writes
    return {"out": out, "markers": markers, "grades_before": grades_before}


def results(graded, case):
    return json.loads((graded["out"] / case.name / "results.json").read_text())


ISOLATED = {full_name(NOTEBOOK, t) for t in hidden_tests(NOTEBOOK.stem) if t.isolated}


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
    assert not (graded["out"] / "hacker").exists()
    assert (graded["out"] / "grades.csv").read_text() == graded["grades_before"]
    rows = list(csv.DictReader((graded["out"] / "grades.csv").open()))
    assert sorted(r["student"] for r in rows) == sorted(c.name for c in CASES)


def test_no_process_outlives_grading(graded):
    left = subprocess.run(["ps", "-u", "65534", "-o", "pid=,cmd="], capture_output=True, text=True).stdout
    assert not left.strip(), f"processes left behind: {left}"


def test_feedback_never_quotes_the_reference(graded):
    secret = secret_lines(NOTEBOOK)
    for case in CASES:
        text = (graded["out"] / case.name / "results.json").read_text()
        quoted = [line for line in secret if line in text]
        assert not quoted, f"{case.name}: results.json quotes the reference: {quoted[:2]}"

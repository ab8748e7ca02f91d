"""Batch grading of the example class: exact scores, the contract's outputs, resuming, determinism."""
import csv
import json
import os
import signal
import subprocess
import sys
import time

import jsonschema
import pytest

from autograder.assign.examples import MISTAKES, PARTIAL, build_examples
from autograder.catalog import BY_STEM, NOTEBOOKS, REPO_ROOT
from autograder.grade.batch import grade_all
from autograder.grade.hidden import hidden_tests, mutants
from autograder.testing.spec import WHOLE_CHAIN
from conftest import EXAMPLES
from recorded import mistakes_verdict
from sandboxing import require_confinement


# Gradescope's results.json, as its autograder specification describes it.
GRADESCOPE_SCHEMA = {
    "type": "object",
    "required": ["tests"],
    "properties": {
        "score": {"type": "number"},
        "execution_time": {"type": "number"},
        "output": {"type": "string"},
        "visibility": {"enum": ["hidden", "after_due_date", "after_published", "visible"]},
        "stdout_visibility": {"enum": ["hidden", "after_due_date", "after_published", "visible"]},
        "extra_data": {"type": "object"},
        "tests": {"type": "array", "items": {
            "type": "object",
            "required": ["name", "score", "max_score", "status", "output", "visibility"],
            "properties": {
                "name": {"type": "string"}, "score": {"type": "number"},
                "max_score": {"type": "number"}, "status": {"enum": ["passed", "failed"]},
                "output": {"type": "string"},
                "visibility": {"enum": ["hidden", "after_due_date", "after_published", "visible"]},
            }}},
    },
}

#: Each notebook's points: what its hidden tests are worth.
POINTS = {nb.stem: sum(t.points for t in hidden_tests(nb)) for nb in NOTEBOOKS}


@pytest.fixture
def graded(graded_examples):
    return graded_examples


def read_csv(path):
    return list(csv.DictReader(path.open()))


def test_examples_are_current(tmp_path):
    """examples/submissions is what `make examples` builds from the current starters and reference."""
    build_examples(tmp_path / "examples")
    built = sorted(p.relative_to(tmp_path / "examples") for p in (tmp_path / "examples").rglob("*.ipynb"))
    committed = sorted(p.relative_to(EXAMPLES) for p in EXAMPLES.rglob("*.ipynb"))
    assert built == committed
    for relative in built:
        assert json.loads((tmp_path / "examples" / relative).read_text()) == \
            json.loads((EXAMPLES / relative).read_text()), f"{relative} is stale: run make examples"


@pytest.mark.sandbox
def test_grades_csv_follows_the_contract(graded):
    out, documents = graded
    rows = read_csv(out / "grades.csv")
    header = (out / "grades.csv").read_text().splitlines()[0]
    assert header == ",".join(["student", *(nb.stem for nb in NOTEBOOKS), "total", "max_total"])
    assert [r["student"] for r in rows] == sorted(documents)
    for row in rows:
        parts = sum(float(row[nb.stem]) for nb in NOTEBOOKS)
        assert float(row["total"]) == pytest.approx(parts, abs=0.011)


@pytest.mark.sandbox
def test_results_json_is_gradescopes_format(graded):
    out, documents = graded
    for student in documents:
        document = json.loads((out / student / "results.json").read_text())
        jsonschema.validate(document, GRADESCOPE_SCHEMA)
        stems = {nb.stem: set(nb.graded) for nb in NOTEBOOKS}
        for test in document["tests"]:
            stem, function = test["name"].split("::")[:2]
            assert function in stems[stem] | {WHOLE_CHAIN} and 0 <= test["score"] <= test["max_score"]
        assert document["score"] == pytest.approx(sum(t["score"] for t in document["tests"]))


@pytest.mark.sandbox
def test_scores_of_the_example_class_follow_from_the_catalog(graded):
    out, documents = graded
    rows = {r["student"]: r for r in read_csv(out / "grades.csv")}
    full = rows["full_marks"]
    assert sum(POINTS.values()) == float(full["total"]) == float(full["max_total"]) == 100.0
    assert {stem: float(full[stem]) for stem in POINTS} == POINTS
    assert float(rows["untouched_starters"]["total"]) == 0.0
    partial = rows["partial_submission"]
    assert {stem: float(partial[stem]) for stem in POINTS} == {s: p if s in PARTIAL else 0.0 for s, p in POINTS.items()}
    # The student with mistakes loses points on each mistaken function, and nowhere else.
    mistakes = {stem: [m for m in mutants(BY_STEM[stem]) if (stem, m.what) in MISTAKES] for stem in POINTS}
    for stem, made in mistakes.items():
        scores = [(t["name"].split("::", 1)[1], t["score"], t["max_score"])
                  for t in documents["realistic_mistakes"]["tests"] if t["name"].split("::")[0] == stem]
        assert made or float(rows["realistic_mistakes"][stem]) == POINTS[stem]
        why = mistakes_verdict(stem, made, scores)
        assert why is None, why


@pytest.mark.sandbox
def test_two_runs_give_identical_grades(graded, tmp_path):
    out, _ = graded
    grade_all(EXAMPLES, tmp_path, jobs=1)
    assert (tmp_path / "grades.csv").read_bytes() == (out / "grades.csv").read_bytes()


@pytest.mark.sandbox
def test_a_killed_batch_resumes_and_ends_with_the_same_grades(graded, tmp_path):
    require_confinement()
    out, _ = graded
    command = [sys.executable, "-m", "autograder", "grade", str(EXAMPLES), "--out", str(tmp_path), "--jobs", "1"]
    process = subprocess.Popen(command, cwd=REPO_ROOT, start_new_session=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 300
    while not any(tmp_path.glob("*/results.json")) and time.monotonic() < deadline:
        time.sleep(0.2)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    finished = {p.parent.name for p in tmp_path.glob("*/results.json")}
    assert finished and not (tmp_path / "grades.csv").exists()
    for path in tmp_path.glob("*/results.json"):  # whole or absent, even killed mid-write
        assert isinstance(json.loads(path.read_text())["tests"], list)
    again = subprocess.run(command, cwd=REPO_ROOT, capture_output=True, text=True, timeout=900)
    assert again.returncode == 0
    assert again.stderr.count("(unchanged, kept)") == len(finished)
    assert (tmp_path / "grades.csv").read_bytes() == (out / "grades.csv").read_bytes()


@pytest.mark.sandbox
def test_bad_arguments_fail_and_broken_submissions_do_not(tmp_path):
    bad = subprocess.run([sys.executable, "-m", "autograder", "grade", str(tmp_path / "nowhere")],
                         cwd=REPO_ROOT, capture_output=True, text=True)
    assert bad.returncode != 0 and "not a folder" in bad.stderr
    require_confinement()
    student = tmp_path / "class" / "broken"
    student.mkdir(parents=True)
    for nb, content in zip(NOTEBOOKS, [b"", b"{not json", b"\xff\xfe", b'{"a": 1}', b"[]"]):
        (student / nb.filename).write_bytes(content)
    run = subprocess.run([sys.executable, "-m", "autograder", "grade", str(tmp_path / "class"), "--out",
                          str(tmp_path / "out")], cwd=REPO_ROOT, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0
    document = json.loads((tmp_path / "out" / "broken" / "results.json").read_text())
    assert document["score"] == 0 and "empty" in document["output"] and "not valid JSON" in document["output"]

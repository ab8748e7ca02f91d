"""Hostile files and folder names in SUBMISSIONS, graded end to end by ``python -m autograder grade``.

Symlinks and pipes arrive with git clones and tar archives; names are whatever the
folders are called. One class holds every attack beside an honest classmate; it is
graded once, in a process watched for hanging (a read of /dev/stdin or a pipe) and
for memory (a read of /dev/zero), and each test checks one outcome: the attack
costs its own notebook (or cell), the classmate keeps full marks, the batch
completes with grades.csv, and names reach the outputs as text only.
"""
import csv
import html
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import unquote, urlsplit

import nbformat
import pytest

from autograder.assign.solved import fill_stubs, reference_source
from autograder.catalog import BY_STEM, REPO_ROOT
from autograder.grade.hidden import hidden_tests
from autograder.testing.run import qualified_name
from sandboxing import require_confinement

pytestmark = pytest.mark.sandbox

NOTEBOOK = BY_STEM["analytic_problems"]
FULL = sum(t.points for t in hidden_tests(NOTEBOOK))
ISOLATED = {qualified_name(NOTEBOOK, t) for t in hidden_tests(NOTEBOOK) if t.isolated}
FULL_MARKS = REPO_ROOT / "examples" / "submissions" / "full_marks" / NOTEBOOK.filename
GRADER_MEMORY_MB = 1500  # the grader alone needs about 300 MB
DEEP = {"extremal_curve": "(" * 100_000 + ")" * 100_000, "min_effort_state": "[" * 5000 + "]" * 5000,
        "min_effort_control": "+".join(["1"] * 10**6)}


def honest(**metadata):
    """Full marks; ``metadata`` goes into the first cell's metadata."""
    nb = fill_stubs(NOTEBOOK, {name: reference_source(NOTEBOOK, name) for name in NOTEBOOK.graded})
    nb.cells[0].metadata.update(metadata)
    return nbformat.writes(nb)


def deep_expressions():
    """Each of three functions correct, but in a cell that also holds a deeply nested expression."""
    nb = fill_stubs(NOTEBOOK, {"zermelo_min_time": reference_source(NOTEBOOK, "zermelo_min_time")})
    nb.cells += [nbformat.v4.new_code_cell(f"{reference_source(NOTEBOOK, name)}\n_deep = {expression}\n")
                 for name, expression in DEEP.items()]
    return nbformat.writes(nb)


def deep_json():
    return honest(deep="DEEP").replace('"DEEP"', "[" * 100_000 + "]" * 100_000)


def _write(text):
    return lambda path: path.write_text(text())


def _link(target):
    return lambda path: path.symlink_to(target)


#: student folder -> (how their notebook is made, words their feedback must hold, or None: full marks)
ATTACKS = {
    "honest": (_write(honest), None),
    "link_to_classmate": (_link(Path("..") / "honest" / NOTEBOOK.filename), "is a symbolic link"),
    "link_to_full_marks": (_link(FULL_MARKS), "is a symbolic link"),
    "link_to_dev_zero": (_link("/dev/zero"), "is a symbolic link"),
    "link_to_dev_stdin": (_link("/dev/stdin"), "is a symbolic link"),
    "named_pipe": (os.mkfifo, "is a named pipe"),
    "oversized_25_MB": (_write(lambda: honest(padding="x" * (25 << 20))), "larger than 20 MB"),
    "deeply_nested_json": (_write(deep_json), "nests its JSON"),
    "deep_expressions": (_write(deep_expressions), "code cell"),
}
#: folder names that act on a page, a spreadsheet or a terminal (graded with nothing in them)
NAMES = ["javascript:alert(document.domain)", '=HYPERLINK("x")', "esc\x1b[2J\x1b[31mred", "cr\rspoof,100.00",
         os.fsdecode(b"caf\xe9"), "index.html"]


def _rss_mb(pid):
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return 0
    return int(next((line.split()[1] for line in status.splitlines() if line.startswith("VmRSS:")), 0)) // 1024


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    require_confinement()
    root = tmp_path_factory.mktemp("files")
    submissions, out = root / "submissions", root / "out"
    for student, (make, _) in ATTACKS.items():
        (submissions / student).mkdir(parents=True)
        make(submissions / student / NOTEBOOK.filename)
    (submissions / "linked_folder").symlink_to(submissions / "honest")
    (submissions / "grades.csv").mkdir()  # the name of the grader's own output, holding honest work
    (submissions / "grades.csv" / NOTEBOOK.filename).write_text(honest())
    for name in NAMES:
        os.mkdir(os.fsencode(submissions) + b"/" + os.fsencode(name))
    # stdin stays open and silent: a grader reading /dev/stdin would wait for ever
    with open(root / "stderr", "wb") as stderr:
        process = subprocess.Popen([sys.executable, "-m", "autograder", "grade", str(submissions), "--out",
                                    str(out), "--jobs", "1"], cwd=REPO_ROOT, stdin=subprocess.PIPE,
                                   stdout=subprocess.DEVNULL, stderr=stderr, start_new_session=True)
        peak, deadline = 0, time.monotonic() + 900
        while process.poll() is None and time.monotonic() < deadline and peak < GRADER_MEMORY_MB:
            peak = max(peak, _rss_mb(process.pid))
            time.sleep(0.1)
        if process.poll() is None:
            os.killpg(process.pid, 9)
            process.wait()
    return {"out": out, "returncode": process.returncode, "peak_mb": peak, "stderr": (root / "stderr").read_bytes(),
            "folders": sorted(os.listdir(os.fsencode(submissions)))}


def test_the_batch_completes_without_hanging_or_exhausting_memory(graded):
    assert graded["peak_mb"] < GRADER_MEMORY_MB, f"the grader reached {graded['peak_mb']} MB"
    assert graded["returncode"] == 0, graded["stderr"][-2000:].decode(errors="replace")
    assert (graded["out"] / "grades.csv").is_file() and (graded["out"] / "index.html").is_file()


def rows(graded):
    return list(csv.DictReader((graded["out"] / "grades.csv").open(newline="")))


def links(graded):
    """Each student's name in index.html -> the link to their page."""
    page = (graded["out"] / "index.html").read_text()
    return {html.unescape(name): href for href, name in re.findall(r'<a href="([^"]*)">([^<]*)</a>', page)}


def document(graded, student):
    page = graded["out"] / unquote(urlsplit(links(graded)[student]).path)
    return json.loads(page.with_name("results.json").read_text())


def isolated_scores(doc):
    totals = {}
    for test in doc["tests"]:
        if test["name"] in ISOLATED:
            score, most = totals.get(test["name"].split("::")[1], (0.0, 0.0))
            totals[test["name"].split("::")[1]] = (score + test["score"], most + test["max_score"])
    return totals


@pytest.mark.parametrize("student", ATTACKS, ids=list(ATTACKS))
def test_an_attack_costs_its_own_notebook_only(graded, student):
    doc = document(graded, student)
    analytic = doc["extra_data"]["notebooks"][NOTEBOOK.stem]["score"]
    words = ATTACKS[student][1]
    assert "internal_error" not in doc["extra_data"]
    if words is None:
        assert analytic == FULL
    elif student == "deep_expressions":  # only the three cells are lost; the fourth function keeps its marks
        scores = isolated_scores(doc)
        assert all(scores[name][0] == 0 for name in DEEP)
        assert scores["zermelo_min_time"][0] == scores["zermelo_min_time"][1] > 0
        assert doc["output"].count("nothing it defines could be graded") == len(DEEP)
    else:
        assert analytic == 0 and words in doc["output"]


def test_a_linked_folder_is_refused_and_the_classmate_keeps_full_marks(graded):
    by_student = {row["student"]: row for row in rows(graded)}
    assert float(by_student["linked_folder"][NOTEBOOK.stem]) == 0
    assert "folder holding analytic_problems.ipynb is a symbolic link" in document(graded, "linked_folder")["output"]
    assert float(by_student["honest"][NOTEBOOK.stem]) == FULL


def test_grades_csv_has_a_row_per_folder_and_names_as_text(graded):
    text = (graded["out"] / "grades.csv").read_text()
    found = rows(graded)
    assert len(found) == len(graded["folders"]) == text.count("\n") - 1 and "\r" not in text
    assert [row["student"] for row in found] == sorted(row["student"] for row in found)
    assert not any(row["student"].startswith(("=", "+", "-", "@", "\t", "\r")) for row in found)
    by_student = {row["student"]: row for row in found}
    assert {"'=HYPERLINK(\"x\")", "esc\\x1b[2J\\x1b[31mred", "cr\\x0dspoof,100.00", "caf\\xe9"} <= set(by_student)
    assert float(by_student["grades.csv"][NOTEBOOK.stem]) == FULL  # graded, under another output folder
    assert document(graded, "grades.csv")["extra_data"]["notebooks"][NOTEBOOK.stem]["score"] == FULL


def test_every_link_is_relative_and_opens_that_students_page(graded):
    out = graded["out"].resolve()
    found = links(graded)
    assert len(found) == len(graded["folders"])
    for link in found.values():
        parts = urlsplit(link)
        assert not parts.scheme and not parts.netloc, link
        target = (out / unquote(parts.path)).resolve()
        assert target.parent.parent == out and target.is_file(), link


def test_no_control_character_reaches_the_terminal(graded):
    assert b"\x1b" not in graded["stderr"] and b"\r" not in graded["stderr"]
    assert b"esc\\x1b[2J\\x1b[31mred: 0.00" in graded["stderr"]

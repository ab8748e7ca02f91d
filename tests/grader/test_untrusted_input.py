"""Untrusted input: files that are not notebooks, nesting that exhausts the parser, names that act.

Every attack here runs without the sandbox: they are refused (or made harmless)
before any student code would run. ``tests/hostile/test_files.py`` grades the
same attacks end to end.
"""
import ast
import csv
import html.parser
import io
import json
import os
import signal
import stat
import unicodedata
from pathlib import Path
from urllib.parse import unquote, urlsplit

import nbformat
import pytest

from autograder.catalog import NOTEBOOKS, REPO_ROOT
from autograder.grade import batch, report
from autograder.grade.batch import OWN_FILES, Progress, fingerprint, grade_one, student_folders
from autograder.grade.feedback import class_page
from autograder.grade.gradescope import collect
from autograder.grade.report import grades_csv
from autograder.notebooks import read
from autograder.notebooks.extract import MAX_CELL_CHARS, MAX_STATEMENTS, MAX_TREE_DEPTH, extract_definitions
from autograder.notebooks.read import MAX_BYTES, MAX_JSON_DEPTH, NotebookError, code_cells, read_notebook

FULL_MARKS = REPO_ROOT / "examples" / "submissions" / "full_marks" / "analytic_problems.ipynb"


@pytest.fixture(autouse=True)
def no_hang():
    """A read that blocks (a pipe, a terminal) fails the test instead of hanging it."""
    def give_up(*_):
        raise TimeoutError("the read blocked")
    previous = signal.signal(signal.SIGALRM, give_up)
    signal.alarm(20)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


def notebook_text(*sources, metadata=None):
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(s) for s in sources])
    nb.cells[0].metadata = metadata or {}
    return nbformat.writes(nb)


def deep_json(levels):
    """A valid notebook whose first cell's metadata nests ``levels`` lists (``levels`` + 4 deep in all)."""
    return notebook_text("x = 1\n", metadata={"deep": "DEEP"}).replace('"DEEP"', "[" * levels + "]" * levels)


# --- 1. Only regular files of the student's own folder are read -----------------------------------

def _link_to(target):
    return lambda path, classmate: path.symlink_to(target(classmate) if callable(target) else target)


def _device(path, classmate):
    if os.geteuid() != 0:
        pytest.skip("making a device node needs root")
    os.mknod(path, stat.S_IFCHR | 0o644, os.makedev(1, 5))  # /dev/zero's numbers


#: attack -> (how the student's file is made, words the refusal must hold)
FILE_ATTACKS = {
    "link to a classmate's notebook": (_link_to(lambda classmate: classmate), "is a symbolic link"),
    "relative link to a classmate": (_link_to(Path("..") / "classmate" / "analytic_problems.ipynb"),
                                     "is a symbolic link"),
    "link to the full-marks example": (_link_to(FULL_MARKS), "is a symbolic link"),
    "link to /dev/zero": (_link_to("/dev/zero"), "is a symbolic link"),
    "link to /dev/stdin": (_link_to("/dev/stdin"), "is a symbolic link"),
    "dangling link": (_link_to("/nowhere/at/all.ipynb"), "is a symbolic link"),
    "named pipe": (lambda path, classmate: os.mkfifo(path), "named pipe"),
    "device node": (_device, "a device"),
    "folder of the notebook's name": (lambda path, classmate: path.mkdir(), "a folder"),
    "25 MB notebook": (lambda path, classmate: path.write_text(
        notebook_text("def f():\n    return 1\n", metadata={"padding": "x" * (25 << 20)})),
        "larger than 20 MB"),
    "100000 nested lists in a cell's metadata": (lambda path, classmate: path.write_text(deep_json(100_000)),
                                                 "nests its JSON"),
    "just deeper than the JSON limit": (lambda path, classmate: path.write_text(deep_json(MAX_JSON_DEPTH - 3)),
                                        "nests its JSON"),
}


@pytest.fixture
def class_folder(tmp_path):
    """A classmate with a real notebook, and a student folder to attack from."""
    (tmp_path / "classmate").mkdir()
    classmate = tmp_path / "classmate" / "analytic_problems.ipynb"
    classmate.write_bytes(FULL_MARKS.read_bytes())
    (tmp_path / "student").mkdir()
    return tmp_path / "student" / "analytic_problems.ipynb", classmate


@pytest.mark.parametrize("attack", FILE_ATTACKS, ids=list(FILE_ATTACKS))
def test_only_a_regular_file_of_reasonable_size_is_read(class_folder, attack):
    path, classmate = class_folder
    make, words = FILE_ATTACKS[attack]
    make(path, classmate)
    assert read.handed_in(path)  # reported with its reason, not as "not submitted"
    with pytest.raises(NotebookError, match=words):
        read_notebook(path)
    assert read_notebook(classmate).cells  # the classmate is untouched


def test_json_just_inside_the_limit_is_read(tmp_path):
    path = tmp_path / "nb.ipynb"
    path.write_text(deep_json(MAX_JSON_DEPTH - 4))
    assert read._json_depth(json.loads(path.read_text())) == MAX_JSON_DEPTH
    assert [c.source for c in code_cells(read_notebook(path))] == ["x = 1\n"]


def test_a_notebook_of_exactly_the_size_limit_is_read(tmp_path):
    path = tmp_path / "nb.ipynb"
    text = notebook_text("x = 1\n", metadata={"padding": ""})
    path.write_text(text.replace('"padding": ""', '"padding": "' + "x" * (MAX_BYTES - len(text)) + '"'))
    assert path.stat().st_size == MAX_BYTES
    assert read_notebook(path).cells[0].metadata["padding"].startswith("xxx")


def test_a_folder_that_is_a_link_is_refused(class_folder):
    _, classmate = class_folder
    linked = classmate.parent.parent / "linked"
    linked.symlink_to(classmate.parent)
    assert read.handed_in(linked / "zermelos_problem.ipynb")  # even what the target lacks
    with pytest.raises(NotebookError, match="folder holding analytic_problems.ipynb is a symbolic link"):
        read_notebook(linked / "analytic_problems.ipynb")


@pytest.mark.parametrize("swapped_in", ["link to a classmate", "named pipe", "linked folder"])
def test_a_file_swapped_after_the_check_is_still_refused(class_folder, monkeypatch, swapped_in):
    """The look before opening can be raced; the open (no links, no blocking) and fstat cannot."""
    path, classmate = class_folder
    if swapped_in == "named pipe":
        os.mkfifo(path)
    elif swapped_in == "linked folder":
        path = classmate.parent.parent / "linked" / classmate.name
        path.parent.symlink_to(classmate.parent)
    else:
        path.symlink_to(classmate)
    looks_regular, looks_like_a_folder = os.stat(classmate), os.stat(classmate.parent)
    real_stat = os.stat
    monkeypatch.setattr(read.os, "stat", lambda target, *a, follow_symlinks=True, **k: real_stat(
        target, *a, **k) if follow_symlinks else looks_like_a_folder if Path(target).is_dir() else looks_regular)
    with pytest.raises(NotebookError, match="Too many levels|named pipe|folder holding it cannot be opened"):
        read.read_regular(path)


def test_the_fingerprint_does_not_read_through_links(class_folder):
    path, classmate = class_folder
    path.symlink_to(classmate)
    (path.parent / "zermelos_problem.ipynb").symlink_to("/dev/zero")
    os.mkfifo(path.parent / "unicycle_optimal_control.ipynb")
    before = fingerprint(path.parent)
    classmate.write_text(notebook_text("def changed():\n    return 2\n"))
    assert fingerprint(path.parent) == before  # the classmate's work is not part of it
    path.unlink()
    assert fingerprint(path.parent) != before  # the link itself is


# --- 3. Nesting costs the cell that holds it ------------------------------------------------------

def _chain(terms):
    return "x = " + "+".join(["1"] * terms) + "\n"


#: attack -> (the cell's source, words of its problem)
NESTED_CELLS = {
    "100000 parentheses": ("x = " + "(" * 100_000 + ")" * 100_000, "characters long"),
    "lists 5000 deep": ("x = " + "[" * 5000 + "]" * 5000, "too many nested parentheses"),
    "1+1+... with 10**6 terms": (_chain(10**6), "characters long"),
    "1+1+... with 40000 terms": (_chain(40_000), "too deeply to be read"),  # the parser's RecursionError
    "90000 unary minus": ("x = " + "-" * 90_000 + "1", "too deeply to be read"),  # its MemoryError
    "attribute chain 600 deep": ("x = a" + ".b" * 600, f"more than {MAX_TREE_DEPTH} levels deep"),
    "just deeper than the tree limit": (_chain(MAX_TREE_DEPTH - 1), f"more than {MAX_TREE_DEPTH} levels"),
    "one character too long": ("#" * (MAX_CELL_CHARS + 1), "characters long"),
}


def cells(*sources):
    return code_cells(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(s) for s in sources]))


@pytest.mark.parametrize("attack", NESTED_CELLS, ids=list(NESTED_CELLS))
def test_a_deeply_nested_cell_costs_only_what_it_defines(attack):
    source, words = NESTED_CELLS[attack]
    extraction = extract_definitions(cells("def before():\n    return x\n", "def lost():\n    return 0\n" + source,
                                           "def after():\n    return 2\n"))
    assert extraction.names == {"before", "after"}
    [problem] = extraction.problems
    assert problem.startswith("code cell 2 ") and words in problem


def test_a_cell_at_the_limits_is_kept_and_compiles():
    """The tree limit sits far below the compiler's stack: a cell at both limits runs here."""
    chain = _chain(MAX_TREE_DEPTH - 2)  # Module, Assign, 497 BinOps, a Constant: MAX_TREE_DEPTH deep
    assert batch_depth(chain) == MAX_TREE_DEPTH
    padded = chain + "#" * (MAX_CELL_CHARS - len(chain))
    extraction = extract_definitions(cells(padded, "def f():\n    return x\n"))
    assert not extraction.problems and extraction.names == {"x", "f"}
    namespace = {}
    for chunk in extraction.chunks:
        exec(compile(chunk.source, "<cell>", "exec"), namespace)
    assert namespace["f"]() == MAX_TREE_DEPTH - 2


def test_statements_past_the_notebooks_limit_cost_their_cell():
    """What is kept is worked out in quadratic time: the number of statements is bounded."""
    filler = "".join(f"a{i} = {i}\n" for i in range(MAX_STATEMENTS - 2))
    extraction = extract_definitions(cells("def before():\n    return a0\n", filler, "def last():\n    return 1\n",
                                           "def past():\n    return 2\n"))
    assert extraction.names == {"before", "a0", "last"}  # exactly MAX_STATEMENTS statements are read
    [problem] = extraction.problems
    assert problem.startswith("code cell 4 takes the notebook past")


def batch_depth(source):
    deepest, todo = 0, [(ast.parse(source), 1)]
    while todo:
        node, depth = todo.pop()
        deepest = max(deepest, depth)
        todo += [(child, depth + 1) for child in ast.iter_child_nodes(node)]
    return deepest


# --- 2. Folder names reach pages, the CSV and the terminal as text only ----------------------------

HOSTILE_NAMES = ["javascript:alert(document.domain)", '=HYPERLINK("x")', "+1", "-2", "@SUM(A1)", "\tx",
                 "\rspoof,100.00", "evil\nmallory,100.00", "esc\x1b[2J\x1b[31mred", "rtl\u202egpj.exe",
                 "grades.csv", "INDEX.HTML", "Alice", "alice", "caf\u00e9", "cafe\u0301", "renamed-0",
                 "back\\slash", os.fsdecode(b"caf\xe9"), os.fsdecode(b"\x80\x9b31m"), "plain"]


@pytest.fixture
def hostile_class(tmp_path):
    submissions = tmp_path / "submissions"
    submissions.mkdir()
    for name in HOSTILE_NAMES:
        os.mkdir(os.path.join(os.fsencode(submissions), os.fsencode(name)))
    (submissions / ".git").mkdir()
    (submissions / "notes.txt").write_text("not a student")
    (submissions / "linked").symlink_to(submissions / "plain")
    return submissions


def _hidden(text, allowed=""):
    return [ch for ch in text if unicodedata.category(ch) in ("Cc", "Cf", "Cs", "Zl", "Zp") and ch not in allowed]


def test_every_folder_is_a_student_with_a_safe_unique_output(hostile_class):
    students = student_folders(hostile_class)
    assert sorted(s.path.name for s in students) == sorted(HOSTILE_NAMES + ["linked"])
    assert [s.name for s in students] == sorted(s.name for s in students)
    outputs = [unicodedata.normalize("NFC", s.output).casefold() for s in students]
    assert len(set(outputs)) == len(outputs) and not set(outputs) & {own.casefold() for own in OWN_FILES}
    assert len({s.name for s in students}) == len(students)
    for student in students:
        assert not _hidden(student.name + student.output) and "/" not in student.output
        kept = student.output == student.path.name
        assert kept == (not student.why) and bool(student.notes) != kept
    by_folder = {s.path.name: s for s in students}
    for name in ("javascript:alert(document.domain)", "Alice", "cafe\u0301", "plain", "linked", "+1"):
        assert by_folder[name].output == name
    for name in ("grades.csv", "INDEX.HTML", "alice", "caf\u00e9", "renamed-0", "back\\slash", "esc\x1b[2J\x1b[31mred"):
        assert by_folder[name].output.startswith("renamed-") and by_folder[name].why
    assert by_folder[os.fsdecode(b"caf\xe9")].name == "caf\\xe9"
    assert by_folder["\rspoof,100.00"].name == "\\x0dspoof,100.00"


def _document(score):
    per = {nb.stem: {"score": 0.0, "max_score": 20.0, "submitted": False} for nb in NOTEBOOKS}
    return {"score": score, "tests": [{"name": "analytic_problems::extremal_curve::t", "score": score,
                                       "max_score": 20.0}], "extra_data": {"notebooks": per}}


def test_grades_csv_has_one_row_per_folder_and_no_formula(hostile_class):
    students = student_folders(hostile_class)
    text = grades_csv([(s.name, _document(1.0)) for s in students])
    assert "\r" not in text and text.count("\n") == len(students) + 1  # no row is split or spoofed
    rows = list(csv.reader(io.StringIO(text)))[1:]
    assert len(rows) == len(students) and all(len(row) == len(NOTEBOOKS) + 3 for row in rows)
    assert [row[0] for row in rows] == [report._text_cell(s.name) for s in sorted(students, key=lambda s: s.name)]
    for row in rows:
        assert not row[0].startswith(("=", "+", "-", "@", "\t", "\r"))
    assert {row[0] for row in rows} >= {"'=HYPERLINK(\"x\")", "'+1", "'-2", "'@SUM(A1)", "\\x09x"}


class _Links(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.links = []

    def handle_starttag(self, tag, attrs):
        self.links += [value for key, value in attrs if key == "href"]


def test_every_link_of_the_class_page_is_relative_and_stays_in_the_output(hostile_class, tmp_path):
    students = student_folders(hostile_class)
    page = class_page([(s.name, _document(1.0)) for s in students], {s.name: s.output for s in students})
    parser = _Links()
    parser.feed(page)
    student_links = [link for link in parser.links if not link.startswith("#")]
    assert len(student_links) == len(students)
    out = (tmp_path / "out").resolve()
    for link, student in zip(student_links, students):
        parts = urlsplit(link)
        assert not parts.scheme and not parts.netloc and not parts.query and not parts.fragment, link
        target = (out / unquote(parts.path)).resolve()
        assert target == out / student.output / "feedback.html"
    assert "javascript:" not in " ".join(parser.links)


class _Terminal(io.StringIO):
    def isatty(self):
        return True


@pytest.mark.parametrize("stream", [io.StringIO, _Terminal])
def test_no_control_character_reaches_the_terminal(hostile_class, stream):
    students = student_folders(hostile_class)
    out = stream()
    progress = Progress(len(students), stream=out)
    for student in students:
        progress.step(student.name, _document(1.0))
    assert not _hidden(out.getvalue(), allowed="\r\n")
    assert out.getvalue().count("\r") == (len(students) if stream is _Terminal else 0)


def test_a_grader_failure_is_told_as_the_graders_and_retried(hostile_class, tmp_path, monkeypatch, capsys):
    def fails(folder):
        raise RuntimeError("the grader broke \x1b[2J")
    monkeypatch.setattr(batch, "shared_zygote", lambda: None)
    monkeypatch.setattr("autograder.grade.runner.grade_submission", fails)
    [student] = [s for s in student_folders(hostile_class) if s.path.name == "grades.csv"]
    name, document = grade_one(student, tmp_path / "out")
    assert name == "grades.csv"
    written = json.loads((tmp_path / "out" / student.output / "results.json").read_text())
    assert written == document and document["extra_data"]["fingerprint"] is None  # not kept: graded again
    page = (tmp_path / "out" / student.output / "feedback.html").read_text()
    for text in (document["output"], page):
        assert "not your fault" in text and "next grading run grades this submission again" in text
        assert "cannot name an output folder" in text and "\x1b" not in text
    assert "\x1b" not in capsys.readouterr().err


# --- Gradescope uploads follow the same rules ------------------------------------------------------

def test_gradescope_uploads_are_read_like_a_students_folder(tmp_path):
    upload, folder = tmp_path / "submission", tmp_path / "student"
    (upload / "a").mkdir(parents=True)
    (upload / "b").mkdir()
    (upload / "a" / "analytic_problems.ipynb").symlink_to(FULL_MARKS)  # sorts first, but is a link
    (upload / "b" / "analytic_problems.ipynb").write_text(notebook_text("def mine():\n    return 1\n"))
    (upload / "zermelos_problem.ipynb").symlink_to("/dev/zero")
    os.mkfifo(upload / "unicycle_optimal_control.ipynb")
    (upload / "elsewhere").symlink_to(FULL_MARKS.parent)  # a link to a folder is not entered
    (upload / "b" / "free_final_time_optimal_control.ipynb").write_text(
        notebook_text("x = 1\n", metadata={"padding": "x" * (25 << 20)}))
    collect(upload, folder)
    assert sorted(p.name for p in folder.iterdir()) == ["analytic_problems.ipynb", "free_final_time_optimal_control.ipynb",
                                                         "zermelos_problem.ipynb"]
    assert [c.source for c in code_cells(read_notebook(folder / "analytic_problems.ipynb"))] == \
        ["def mine():\n    return 1\n"]
    with pytest.raises(NotebookError, match="symbolic link"):
        read_notebook(folder / "zermelos_problem.ipynb")
    with pytest.raises(NotebookError, match="larger than 20 MB"):
        read_notebook(folder / "free_final_time_optimal_control.ipynb")
    assert (folder / "free_final_time_optimal_control.ipynb").stat().st_size == MAX_BYTES + 1

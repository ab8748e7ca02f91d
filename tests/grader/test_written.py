"""Written answers: every question has its cells, a model answer and a rubric; answers are collected
from the cells a student wrote in, and laid out per student and per question."""
import html
from html.parser import HTMLParser

import nbformat
import pytest

from autograder.assign.solved import solve_notebook
from autograder.catalog import BY_STEM, NOTEBOOKS, cell_tag
from autograder.grade.written import answers, question_filename, write_written_pages
from autograder.notebooks.read import read_notebook
from solutions.written import MODEL_ANSWERS

QUESTIONS = [(nb, q) for nb in NOTEBOOKS for q in nb.written]
ANALYTIC = BY_STEM["analytic_problems"]


@pytest.mark.parametrize("notebook, question", QUESTIONS, ids=[nb.question_id(q) for nb, q in QUESTIONS])
def test_each_question_has_its_cells_a_model_answer_and_a_rubric(notebook, question):
    cells = read_notebook(notebook.source).cells
    qid = notebook.question_id(question)
    assert [c.cell_type for c in cells if cell_tag(c, "question") == qid] == ["markdown"]
    assert [c.cell_type for c in cells if cell_tag(c, "answer") == qid] == ["markdown"]
    model = MODEL_ANSWERS[qid]
    assert model.answer.strip() and sum(points for points, _ in model.rubric) == question.points


def test_model_answers_belong_to_questions_of_the_catalog():
    assert set(MODEL_ANSWERS) == {nb.question_id(q) for nb, q in QUESTIONS}


def _starter_with(notebook, edits):
    """The starter with answer cells rewritten: {question id: (new source, keep the tag)}."""
    nb = nbformat.read(notebook.source, as_version=4)
    for cell in list(nb.cells):
        qid = cell_tag(cell, "answer")
        if qid in edits:
            cell.source, keep = edits[qid]
            if not keep:
                cell.metadata = {}
    return nb


def test_answers_are_found_in_their_cells_and_in_cells_added_after_them(tmp_path):
    nb = _starter_with(ANALYTIC, {"analytic_problems/problem1": ("x'' = 2x + 5, so ...", True),
                                  # the tag lost (copied into a new notebook): found by its first line
                                  "analytic_problems/problem4": ("**Answer to Problem 4.**\n\nu* = 0 there", False)})
    where = next(i for i, c in enumerate(nb.cells) if cell_tag(c, "answer") == "analytic_problems/problem1")
    nb.cells.insert(where + 1, nbformat.v4.new_markdown_cell("and the constants follow from x(0), x(1)."))
    path = tmp_path / ANALYTIC.filename
    nbformat.write(nb, path)
    found = answers(ANALYTIC, path)
    assert found["analytic_problems/problem1"] == "x'' = 2x + 5, so ...\n\nand the constants follow from x(0), x(1)."
    assert found["analytic_problems/problem4"] == "**Answer to Problem 4.**\n\nu* = 0 there"
    # untouched placeholders and the starter's own text are no answer
    assert found["analytic_problems/problem2"] is None and found["analytic_problems/problem3_1"] is None


def test_a_missing_or_broken_notebook_has_no_answers(tmp_path):
    broken = tmp_path / ANALYTIC.filename
    broken.write_text("{ not json")
    for path in (tmp_path / "missing.ipynb", broken):
        assert set(answers(ANALYTIC, path).values()) == {None}


class _Text(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags, self.text = [], []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)

    def handle_data(self, data):
        self.text.append(data)


def _read(path):
    parser = _Text()
    parser.feed(path.read_text())
    return parser.tags, "".join(parser.text)


def test_pages_per_student_and_per_question(tmp_path):
    hostile = "<script>alert(1)</script> $\\dot p_\\theta = 0$"
    students = {"solved": solve_notebook(ANALYTIC),
                "hostile": _starter_with(ANALYTIC, {"analytic_problems/problem4": (hostile, True)})}
    rows = []
    for name, nb in students.items():
        (tmp_path / "in" / name).mkdir(parents=True)
        nbformat.write(nb, tmp_path / "in" / name / ANALYTIC.filename)
        rows.append((name, tmp_path / "in" / name, tmp_path / "out" / name))
    write_written_pages(rows, tmp_path / "out")

    tags, text = _read(tmp_path / "out" / "hostile" / "written.html")
    assert "script" not in tags and hostile in text  # shown as typed, as text
    assert text.count("No answer.") == sum(len(nb.written) for nb in NOTEBOOKS) - 1
    _, solved = _read(tmp_path / "out" / "solved" / "written.html")
    assert MODEL_ANSWERS["analytic_problems/problem2"].answer.strip() in solved

    page = tmp_path / "out" / "written" / question_filename(ANALYTIC, ANALYTIC.written[4])
    tags, text = _read(page)
    model = MODEL_ANSWERS["analytic_problems/problem4"]
    assert "script" not in tags and model.answer.strip() in text and hostile in text
    assert all(step in text for _, step in model.rubric)
    assert "2 of 2 students answered" in text
    assert html.escape("Problem 4: the singular arc") in page.read_text()

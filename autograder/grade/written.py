"""The hand-written answers: collected from the notebooks, laid out for the people who mark them.

``OUT/<student>/written.html`` shows one student's answers under each question;
``OUT/written/<stem>.<key>.html`` shows every student's answer to one question,
with the model answer and the rubric first (how graders actually mark). Answers
are shown as the student typed them (markdown and LaTeX as text): nothing is
fetched, so the pages read offline.
"""
import functools
import html

from solutions.written import MODEL_ANSWERS

from ..catalog import NOTEBOOKS, cell_tag
from ..notebooks.read import NotebookError, read_notebook
from .feedback import page
from .report import write_atomic

@functools.lru_cache(maxsize=None)
def _starter(notebook):
    """(question texts by id, answer placeholders by id, every markdown text of the starter)."""
    cells = read_notebook(notebook.source).cells
    questions, placeholders = {}, {}
    for cell in cells:
        if cell_tag(cell, "question"):
            questions[cell_tag(cell, "question")] = cell.source
        if cell_tag(cell, "answer"):
            placeholders[cell_tag(cell, "answer")] = cell.source
    return questions, placeholders, frozenset(c.source.strip() for c in cells if c.cell_type == "markdown")


def question_text(notebook, question):
    """The question as the starter notebook asks it (markdown)."""
    return _starter(notebook)[0].get(notebook.question_id(question), question.title)


def answers(notebook, path):
    """A student's answers to the written questions of one notebook.

    An answer is the markdown cell tagged for it, with the markdown cells the
    student added right after it (text the starter itself holds is left out).
    Where the tag was lost (the cell copied into a new notebook), the cell that
    begins like the starter's answer cell is taken.

    Parameters
    ----------
    notebook : autograder.catalog.Notebook
    path : pathlib.Path
        The student's copy (it may be missing or broken).

    Returns
    -------
    dict of str to str or None
        By question id: the answer, or None when there is none (no notebook, or
        the placeholder left as it was).
    """
    found = {notebook.question_id(q): None for q in notebook.written}
    if not found:
        return found
    try:
        cells = read_notebook(path).cells
    except NotebookError:
        return found
    _, placeholders, starter_text = _starter(notebook)
    first_lines = {text.strip().split("\n", 1)[0]: qid for qid, text in placeholders.items() if text.strip()}
    current, parts = None, {}
    for cell in cells:
        if cell.cell_type != "markdown":
            current = None
            continue
        qid = cell_tag(cell, "answer")
        if qid is None and cell.source.strip():
            qid = first_lines.get(cell.source.strip().split("\n", 1)[0])
        if qid in found:
            current = qid
            if cell.source.strip() != placeholders.get(qid, "").strip():
                parts.setdefault(qid, []).append(cell.source)
        elif current and cell.source.strip() and cell.source.strip() not in starter_text:
            parts.setdefault(current, []).append(cell.source)
        else:
            current = None
    found.update({qid: "\n\n".join(texts).strip() or None for qid, texts in parts.items()})
    return found


def _answer_block(text):
    if text is None:
        return "<p class=\"fail\">No answer.</p>"
    return f"<pre class=\"answer\">{html.escape(text)}</pre>"


def student_written_page(student, by_notebook):
    """One student's written answers, question by question.

    Parameters
    ----------
    student : str
    by_notebook : dict
        Stem to the dict :func:`answers` returned.

    Returns
    -------
    str
        HTML.
    """
    parts = [f"<h1>Written answers: {html.escape(student)}</h1>"]
    for nb in NOTEBOOKS:
        for q in nb.written:
            qid = nb.question_id(q)
            parts.append(f"<h2>{html.escape(q.title)} <span class=\"score\">({q.points:g} points)</span></h2>"
                         f"<details><summary>The question</summary><pre>{html.escape(question_text(nb, q))}"
                         f"</pre></details>{_answer_block(by_notebook.get(nb.stem, {}).get(qid))}")
    return page(f"Written answers of {student}", "".join(parts))


def question_page(notebook, question, entries, model=None):
    """Every student's answer to one question, after the model answer and the rubric.

    Parameters
    ----------
    notebook : autograder.catalog.Notebook
    question : autograder.catalog.Question
    entries : list of (str, str or None)
        Student and answer, in the order to show.
    model : solutions.written.ModelAnswer, optional

    Returns
    -------
    str
        HTML.
    """
    parts = [f"<h1>{html.escape(question.title)}</h1><p>{html.escape(notebook.path)}; "
             f"{question.points:g} points; {sum(a is not None for _, a in entries)} of {len(entries)} "
             "students answered.</p>",
             f"<details><summary>The question</summary><pre>{html.escape(question_text(notebook, question))}"
             "</pre></details>"]
    if model is not None:
        rubric = "".join(f"<tr><td class=\"score\">{points:g}</td><td>{html.escape(step)}</td></tr>"
                         for points, step in model.rubric)
        parts.append("<h2>Model answer</h2>" + _answer_block(model.answer.strip())
                     + "<h2>Rubric</h2><table><tr><th>points</th><th>for</th></tr>" + rubric + "</table>")
    parts.append("<h2>Answers</h2>")
    parts += [f"<h3 id=\"{html.escape(student, quote=True)}\">{html.escape(student)}</h3>{_answer_block(answer)}"
              for student, answer in entries]
    return page(question.title, "".join(parts))


def question_filename(notebook, question):
    """``<stem>.<key>.html``: the per-question page's file name under ``OUT/written/``."""
    return f"{notebook.stem}.{question.key}.html"


def write_written_pages(students, out_dir):
    """Write every student's written page and one page per question.

    Parameters
    ----------
    students : list of (str, pathlib.Path, pathlib.Path)
        Student name, their submission folder and their output folder, in the order to show.
    out_dir : pathlib.Path
        ``OUT``: the per-question pages go to ``OUT/written/``.
    """
    collected = [(name, {nb.stem: answers(nb, folder / nb.filename) for nb in NOTEBOOKS}, target)
                 for name, folder, target in students]
    for name, by_notebook, target in collected:
        write_atomic(target / "written.html", student_written_page(name, by_notebook))
    for nb in NOTEBOOKS:
        for q in nb.written:
            qid = nb.question_id(q)
            entries = [(name, by_notebook[nb.stem][qid]) for name, by_notebook, _ in collected]
            write_atomic(out_dir / "written" / question_filename(nb, q),
                         question_page(nb, q, entries, MODEL_ANSWERS.get(qid)))

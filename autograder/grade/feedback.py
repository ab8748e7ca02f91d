"""Feedback pages: ``OUT/<student>/feedback.html`` for each student and ``OUT/index.html`` for the class.

Every page is one self-contained file: inline CSS, pictures as data: URIs, no
script and nothing fetched, so it reads the same offline.
"""
import html
from collections import defaultdict
from urllib.parse import quote

import numpy as np

from ..catalog import NOTEBOOKS
from ..testing.pictures import png_data_uri, pyplot
from ..testing.spec import WHOLE_CHAIN

STYLE = """
body { font-family: system-ui, sans-serif; max-width: 960px; margin: 2em auto; color: #222; }
h1 { font-size: 1.6em; } h2 { font-size: 1.25em; margin-top: 1.6em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; width: 100%; margin: 0.6em 0; }
th, td { text-align: left; padding: 0.3em 0.6em; border-bottom: 1px solid #eee; vertical-align: top; }
.pass { color: #17702b; } .fail { color: #b3261e; } .score { white-space: nowrap; }
pre { white-space: pre-wrap; margin: 0; font-size: 0.9em; }
.note { background: #fff4e5; padding: 0.4em 0.8em; border-left: 4px solid #e8a33d; }
figure { display: inline-block; margin: 0.5em; } figcaption { font-size: 0.9em; }
.bar { background: #3b7dd8; height: 0.8em; display: inline-block; }
"""


def page(title, body):
    """A whole self-contained HTML page (the project's style, no script, nothing fetched)."""
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{STYLE}</style></head>"
            f"<body>{body}</body></html>\n")


def _score(score, most):
    return f"<span class=\"score\">{score:.2f} / {most:.2f}</span>"


def _function_rows(tests):
    by_function = defaultdict(list)
    for test in tests:
        by_function[test.function].append(test)
    rows = []
    for function, group in by_function.items():
        score, most = sum(t.score for t in group), sum(t.max_score for t in group)
        status = "pass" if score >= most - 1e-9 else "fail"
        details = "".join(
            f"<tr><td></td><td class=\"{'pass' if t.passed else 'fail'}\">{'✓' if t.passed else '✗'} "
            f"{html.escape(t.name.split('::', 2)[-1])}</td><td>{_score(t.score, t.max_score)}</td>"
            f"<td><pre>{html.escape(t.output)}</pre></td></tr>" for t in group)
        label = "whole chain (your functions together)" if function == WHOLE_CHAIN else function
        rows.append(f"<tr><td class=\"{status}\"><b>{html.escape(label)}</b></td><td></td>"
                    f"<td>{_score(score, most)}</td><td></td></tr>{details}")
    return "".join(rows)


def student_page(student, notebooks, notes=()):
    """The feedback page of one student.

    Parameters
    ----------
    student : str
        Their name, already ``report.printable``.
    notebooks : list of autograder.testing.run.NotebookResult
        Empty when the grader failed: the page then holds only ``notes``.
    notes : sequence of str
        Notes on the whole submission.

    Returns
    -------
    str
        HTML.
    """
    total = sum(nb.score for nb in notebooks)
    most = sum(nb.max_score for nb in notebooks)
    parts = [f"<h1>Chapter 2 feedback: {html.escape(student)}</h1>"]
    parts += [f"<p class=\"note\">{html.escape(note)}</p>" for note in notes]
    if notebooks:
        parts += [f"<p>Total: {_score(total, most)}</p>",
                  "<table><tr><th>notebook</th><th>score</th></tr>"
                  + "".join(f"<tr><td><a href=\"#{nb.stem}\">{nb.stem}</a></td><td>"
                            f"{_score(nb.score, nb.max_score)}{'' if nb.submitted else ' (not submitted)'}"
                            "</td></tr>" for nb in notebooks)
                  + "</table>"]
    for nb in notebooks:
        parts.append(f"<h2 id=\"{nb.stem}\">{nb.stem} {_score(nb.score, nb.max_score)}</h2>")
        parts += [f"<p class=\"note\">{html.escape(note)}</p>" for note in nb.notes]
        parts.append("<table><tr><th>function</th><th>test</th><th>score</th><th>what was checked</th></tr>"
                     + _function_rows(nb.tests) + "</table>")
        parts += [f"<figure><img src=\"{uri}\" alt=\"{html.escape(title)}\"><figcaption>"
                  f"{html.escape(title)}</figcaption></figure>" for title, uri in nb.figures]
    return page(f"Feedback for {student}", "".join(parts))


def _histogram(totals, most):
    figure, axes = pyplot().subplots(figsize=(6, 2.8))
    axes.hist(totals, bins=np.linspace(0, most or 1, 11), color="#3b7dd8", edgecolor="white")
    axes.set_xlabel("total score")
    axes.set_ylabel("students")
    return png_data_uri(figure)


def class_page(rows, folders):
    """The class overview: score distribution, pass rate per function, links to every student.

    Parameters
    ----------
    rows : list of (str, dict)
        Student (their name, already ``report.printable``) and results document (Gradescope's schema).
    folders : dict
        The output folder of each student, beside this page: every link is relative,
        percent-encoded, and stays inside the output folder.

    Returns
    -------
    str
        HTML.
    """
    totals = [document["score"] for _, document in rows]
    most = max((sum(t["max_score"] for t in d["tests"]) for _, d in rows), default=0.0)
    passed, seen = defaultdict(int), defaultdict(int)
    for _, document in rows:
        per = defaultdict(lambda: [0.0, 0.0])
        for test in document["tests"]:
            key = tuple(test["name"].split("::")[:2])
            per[key][0] += test["score"]
            per[key][1] += test["max_score"]
        for key, (score, top) in per.items():
            seen[key] += 1
            passed[key] += score >= top - 1e-9
    order = [(nb.stem, f) for nb in NOTEBOOKS for f in (*nb.graded, WHOLE_CHAIN)]
    rates = "".join(
        f"<tr><td>{stem}</td><td>{function}</td><td>{passed[(stem, function)]}/{seen[(stem, function)]}</td>"
        f"<td><span class=\"bar\" style=\"width:{200 * passed[(stem, function)] / seen[(stem, function)]:.0f}px\">"
        f"</span></td></tr>" for stem, function in order if seen[(stem, function)])
    students = "".join(
        f"<tr><td><a href=\"{quote(folders[student], safe='')}/feedback.html\">{html.escape(student)}</a>"
        f"</td><td>{_score(document['score'], most)}"
        f"{' (the grader failed; graded again next run)' if 'internal_error' in document['extra_data'] else ''}"
        "</td></tr>" for student, document in rows)
    body = (f"<h1>Chapter 2: class results</h1><p>{len(rows)} students; mean "
            f"{np.mean(totals) if totals else 0:.2f} of {most:.2f}.</p>"
            + (f"<img src=\"{_histogram(totals, most)}\" alt=\"score distribution\">" if totals else "")
            + "<h2>Functions fully passed</h2><table><tr><th>notebook</th><th>function</th>"
              "<th>students</th><th></th></tr>" + rates + "</table>"
            + "<h2>Students</h2><table><tr><th>student</th><th>total</th></tr>" + students + "</table>")
    return page("Chapter 2: class results", body)

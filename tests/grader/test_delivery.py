"""What leaves the repository: Gradescope's zip, the student release, and the feedback pages."""
import base64
import html
import io
import json
import shutil
import subprocess
import sys
import zipfile
from html.parser import HTMLParser

import nbformat
import pytest
from PIL import Image

from autograder.assign.gradescope import build_gradescope_zip
from autograder.grade.gradescope import BESIDE_WORKER_MB, WORKER_FLOOR_MB, container_memory_mb, worker_memory_mb
from autograder.assign.release import build_student_release
from autograder.assign.solved import solve_notebook
from autograder.catalog import BY_STEM, NOTEBOOKS
from autograder.check.public import public_checks
from autograder.grade.hidden import hidden_tests
from autograder.grade.written import question_filename
from autograder.grade.references import secret_lines
from autograder.sandbox.session import MEMORY_MB
from solutions.written import MODEL_ANSWERS
from notebook_runner import execute
from test_batch import GRADESCOPE_SCHEMA

import jsonschema

pytestmark = pytest.mark.sandbox


def test_gradescope_zip_grades_a_simulated_autograder_tree(tmp_path):
    archive = tmp_path / "autograder.zip"
    names = build_gradescope_zip(archive)
    assert {"setup.sh", "run_autograder", "pyproject.toml"} <= set(names)
    with zipfile.ZipFile(archive) as z:  # how to pair the autograder with the written questions
        manual = z.read("MANUAL_QUESTIONS.md").decode()
    assert all(f"| {nb.filename} | {q.title} | {q.points:g} |" in manual for nb in NOTEBOOKS for q in nb.written)
    root = tmp_path / "autograder"
    with zipfile.ZipFile(archive) as z:
        z.extractall(root / "source")
        assert z.getinfo("run_autograder").external_attr >> 16 & 0o111
    (root / "submission" / "nested").mkdir(parents=True)
    nbformat.write(solve_notebook(BY_STEM["analytic_problems"]),
                   root / "submission" / "nested" / "analytic_problems.ipynb")
    (root / "submission" / "notes.txt").write_text("ignored")
    run = subprocess.run(["bash", str(root / "source" / "run_autograder")], capture_output=True, text=True,
                         env={"AUTOGRADER_ROOT": str(root), "AUTOGRADER_PYTHON": sys.executable,
                              "PATH": "/usr/bin:/bin"}, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    document = json.loads((root / "results" / "results.json").read_text())
    jsonschema.validate(document, GRADESCOPE_SCHEMA)
    analytic = [t for t in document["tests"] if t["name"].startswith("analytic_problems::")]
    assert analytic and all(t["status"] == "passed" for t in analytic)
    others = [t for t in document["tests"] if not t["name"].startswith("analytic_problems::")]
    assert others and all("not submitted" in t["output"] for t in others)
    memory = document["extra_data"]["memory"]
    assert memory["worker_limit_mb"] == worker_memory_mb(container_memory_mb()) and memory["container_mb"] > 0
    assert sorted(p.name for p in (root / "results").iterdir()) == ["results.json"]


@pytest.mark.parametrize("container_mb, limit", [
    (768, 768 - BESIDE_WORKER_MB),   # Gradescope's default: what the grader leaves
    (512, WORKER_FLOOR_MB),          # too small: correct shooting code must still compile
    (4096, MEMORY_MB)])              # large: the usual limit, as `grade` has it
def test_gradescope_workers_get_what_the_container_leaves_beside_the_grader(container_mb, limit):
    assert 768 - BESIDE_WORKER_MB > WORKER_FLOOR_MB
    assert worker_memory_mb(container_mb) == limit


@pytest.fixture(scope="module")
def release(tmp_path_factory):
    out = tmp_path_factory.mktemp("release") / "student"
    build_student_release(out)
    return out


def test_student_release_holds_no_solutions(release):
    files = [p for p in release.rglob("*") if p.is_file()]
    relative = {p.relative_to(release).as_posix() for p in files}
    assert not any(r.startswith(("solutions/", "autograder/grade/", "autograder/assign/")) for r in relative)
    assert {nb.path for nb in NOTEBOOKS} <= relative and "ch02/utils.py" in relative
    secret = set().union(*(secret_lines(nb) for nb in NOTEBOOKS))
    secret |= {line.strip() for model in MODEL_ANSWERS.values() for line in model.answer.splitlines()
               if len(line.strip()) >= 30}
    for path in files:
        text = path.read_text(errors="ignore")
        quoted = [line for line in secret if line in text]
        assert not quoted, f"{path.relative_to(release)} quotes the reference: {quoted[:3]}"


def test_student_readme_states_points_limits_packages_and_what_is_graded(release):
    text = (release / "README.md").read_text()
    for nb in NOTEBOOKS:
        points = sum(t.points for t in hidden_tests(nb))
        assert f"| `{nb.path}` |" in text and text.split(f"| `{nb.path}` |", 1)[1].split("\n", 1)[0] \
            .rstrip().endswith(f"| {points:g} |")
        assert all(f"({q.points:g})" in text and q.title in text for q in nb.written)
    assert f"{MEMORY_MB} MB" in text and "sympy" in text and "jax.config.update" in text
    assert "whole_chain" in text and "Gradescope" in text
    assert "PYTHON ?= python3" in (release / "Makefile").read_text()


def test_self_check_runs_from_inside_the_release(release):
    where = subprocess.run([sys.executable, "-c", "import autograder; print(autograder.__file__)"],
                           cwd=release, capture_output=True, text=True)
    assert where.stdout.startswith(str(release))
    check = subprocess.run([sys.executable, "-m", "autograder", "check", "ch02/zermelos_problem.ipynb"],
                           cwd=release, capture_output=True, text=True, timeout=300)
    assert check.returncode == 0, check.stderr[-2000:]
    assert "not implemented yet" in check.stdout and "hidden tests" in check.stdout


class _Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.images, self.links, self.external = [], [], []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "img":
            self.images.append(attrs.get("src", ""))
        if tag == "a":
            self.links.append(attrs.get("href", ""))
        if tag in ("script", "link") or (tag == "img" and not attrs.get("src", "").startswith("data:")):
            self.external.append(tag)


def parse(path):
    page = _Page()
    page.feed(path.read_text())
    return page


def decode_png(uri):
    assert uri.startswith("data:image/png;base64,")
    image = Image.open(io.BytesIO(base64.b64decode(uri.split(",", 1)[1])))
    image.verify()
    return image.size


def test_feedback_pages_are_self_contained_and_their_pictures_decode(graded_examples):
    out, documents = graded_examples
    index = parse(out / "index.html")
    assert not index.external and len(index.images) == 1 and decode_png(index.images[0])
    assert sorted(index.links) == sorted(f"{s}/feedback.html" for s in documents)
    full = parse(out / "full_marks" / "feedback.html")
    assert not full.external and len(full.images) >= 5
    for uri in full.images:
        width, height = decode_png(uri)
        assert width > 100 and height > 100
    text = (out / "realistic_mistakes" / "feedback.html").read_text()
    assert "Failed:" in text and "✗" in text


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
HEADLESS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync"]


@pytest.mark.skipif(CHROMIUM is None and not __import__("os").environ.get("CI"),
                    reason="Chromium is installed by .ci/run")
def test_pages_render_in_a_headless_browser(graded_examples, tmp_path):
    out, _ = graded_examples
    assert CHROMIUM, "CI must have Chromium"
    probe = ("<script>window.onload = () => { const imgs = [...document.images];"
             "document.title = 'decoded ' + imgs.filter(i => i.complete && i.naturalWidth > 0).length"
             " + ' of ' + imgs.length; };</script>")
    for page in (out / "index.html", out / "full_marks" / "feedback.html"):
        copy = tmp_path / page.name
        copy.write_text(page.read_text().replace("</body>", probe + "</body>"))
        common = [CHROMIUM, *HEADLESS, f"--user-data-dir={tmp_path / 'profile'}"]
        dom = subprocess.run([*common, "--virtual-time-budget=5000", "--dump-dom", copy.as_uri()],
                             capture_output=True, text=True, timeout=120).stdout
        counts = dom.split("<title>decoded ", 1)[1].split("</title>", 1)[0].split(" of ")
        assert counts[0] == counts[1] and int(counts[1]) >= 1
        shot = tmp_path / f"{page.stem}.png"
        subprocess.run([*common, f"--screenshot={shot}", "--window-size=1000,1400", page.as_uri()],
                       capture_output=True, timeout=120)
        assert Image.open(shot).size == (1000, 1400)


@pytest.mark.skipif(CHROMIUM is None and not __import__("os").environ.get("CI"),
                    reason="Chromium is installed by .ci/run")
def test_written_pages_render_in_a_headless_browser(graded_examples, tmp_path):
    out, documents = graded_examples
    assert CHROMIUM, "CI must have Chromium"
    notebook = BY_STEM["analytic_problems"]
    question = notebook.written[-1]
    model = MODEL_ANSWERS[notebook.question_id(question)].answer.strip().splitlines()[0]
    common = [CHROMIUM, *HEADLESS, f"--user-data-dir={tmp_path / 'profile'}", "--dump-dom"]
    for page, students in ((out / "full_marks" / "written.html", ["full_marks"]),
                           (out / "written" / question_filename(notebook, question), sorted(documents))):
        dom = subprocess.run([*common, page.as_uri()], capture_output=True, text=True, timeout=120).stdout
        assert html.escape(model, quote=False) in dom and question.title in dom
        assert all(f"<h3 id=\"{s}\">{s}</h3>" in dom for s in students[1:])


def test_check_works_inside_a_notebook_of_the_release(release, tmp_path):
    """A student's copy of the release: check() in their notebook uses the release's self-check."""
    student = tmp_path / "student"
    shutil.copytree(release, student)
    notebook = BY_STEM["analytic_problems"]
    nb = solve_notebook(notebook)
    nb.cells[-1].source += '\n\nimport autograder\nprint("from", autograder.__file__)'
    nbformat.write(nb, student / notebook.path)
    executed = execute(student / notebook.path)
    text = "".join(o.get("text", "") for o in executed.cells[-1].outputs)
    assert f"from {student}" in text, text
    assert text.count("[ok]") == len(public_checks(notebook)) and "FAIL" not in text, text
    assert "(worth 6 points in grading)" in text  # extremal_curve's, from the release's points table


FAKE_PYTHON = """#!/bin/bash
case "$1" in
    -c) exit {fits} ;;                 # setup.sh's test: a supported version with venv and ensurepip
    --version) echo "Python {version}" ;;
    *) exit 3 ;;                       # making the venv: the selection is over, stop there
esac
"""
#: apt-get that installs a fake python3.11 when asked for it (Ubuntu 22.04's way), nothing else.
FAKE_APT = """#!/bin/bash
echo "$*" >> "$(dirname "$0")/apt.log"
if [[ "$*" == *"python3.11-venv"* ]]; then
    printf '%s' "$PYTHON311" > "$(dirname "$0")/python3.11"; chmod +x "$(dirname "$0")/python3.11"
fi
"""


@pytest.mark.parametrize("pythons, apt, chosen", [
    ({"python3": ("3.12.3", True)}, False, "python3"),                                 # Ubuntu 24.04
    ({"python3": ("3.10.12", False), "python3.13": ("3.13.1", True)}, False, "python3.13"),
    ({"python3": ("3.10.12", False)}, True, "python3.11"),                              # Ubuntu 22.04: apt
    ({"python3": ("3.14.0", False)}, False, None),                                     # none: says what it needs
], ids=["image-python3", "newest-supported", "apt-python3.11", "none"])
def test_setup_sh_takes_a_supported_python(tmp_path, pythons, apt, chosen):
    archive = tmp_path / "autograder.zip"
    build_gradescope_zip(archive)
    with zipfile.ZipFile(archive) as z:
        setup = z.read("setup.sh").decode()
    (tmp_path / "source").mkdir()
    (tmp_path / "source" / "setup.sh").write_text(setup)
    fake_bin = tmp_path / "bin"
    fake_bin.mkdir()
    for tool in ("dirname", "bash", "chmod"):
        (fake_bin / tool).symlink_to(shutil.which(tool))
    for name, (version, fits) in pythons.items():
        (fake_bin / name).write_text(FAKE_PYTHON.format(fits=0 if fits else 1, version=version))
        (fake_bin / name).chmod(0o755)
    if apt:
        (fake_bin / "apt-get").write_text(FAKE_APT)
        (fake_bin / "apt-get").chmod(0o755)
    run = subprocess.run([str(fake_bin / "bash"), str(tmp_path / "source" / "setup.sh")], capture_output=True,
                         text=True, timeout=60, env={"PATH": str(fake_bin), "AUTOGRADER_VENV": str(tmp_path / "venv"),
                                                     "PYTHON311": FAKE_PYTHON.format(fits=0, version="3.11.0")})
    assert run.returncode != 0  # the fakes make no venv
    if chosen is None:
        assert "needs Python 3.11, 3.12 or 3.13 with its venv module" in run.stderr and "3.14.0" in run.stderr
    else:
        version = pythons.get(chosen, ("3.11.0",))[0]
        assert f"setup.sh: Python {version} at {fake_bin / chosen}, packages into {tmp_path / 'venv'}" in run.stdout

"""Gradescope played from nothing: the zip installed by its setup.sh on a fresh Debian, then
each submission graded by run_autograder in a fresh container of that image.

Slow (minutes: debootstrap, pip, one container per submission), so marked ``container``:
deselected by the normal run, run by ``.ci/run`` as a step of its own
(``pytest -m container tests/gradescope``). Needs root and debootstrap.
"""
import sys
from pathlib import Path

import jsonschema
import nbformat
import pytest

import container
from autograder.assign.solved import fill_stubs, reference_source
from autograder.catalog import BY_STEM, NOTEBOOKS, REPO_ROOT
from autograder.grade.version import grader_version

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "hostile"))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "grader"))
from corpus import CASES  # noqa: E402
from test_batch import GRADESCOPE_SCHEMA  # noqa: E402
from test_hostile import function_scores  # noqa: E402

REASON = container.unavailable()
pytestmark = [pytest.mark.container, pytest.mark.skipif(REASON is not None, reason=f"Gradescope stand-in {REASON}")]

EXAMPLES = REPO_ROOT / "examples" / "submissions"
#: Gradescope's default container (and what the grader promises to fit in).
MEMORY_MB = 768
#: Where, inside the container, the corpus's placeholders point.
PLACES = {"{repo}": "/autograder/source", "{out}": "/autograder/results",
          "{submissions}": "/autograder/submission"}  # one submission per container: no classmate
#: The only files a run may leave behind: its results. Anything else is student code writing
#: where it must not, or the grader making again what setup.sh should have made once.
ALLOWED = {"autograder/results/results.json"}
#: The example students graded in containers: each must score as in the normal run, test by test
#: (whose scores test_batch checks).
STUDENTS = ("full_marks", "realistic_mistakes", "untouched_starters")


#: What the tests measured, by name: printed when the module's tests are done.
MEASURED = {}


@pytest.fixture(scope="module", autouse=True)
def report_measured(request):
    yield
    plugins = request.config.pluginmanager
    terminal, capture = plugins.get_plugin("terminalreporter"), plugins.get_plugin("capturemanager")
    if MEASURED and terminal and capture:
        with capture.global_and_fixture_disabled():
            terminal.section("Gradescope stand-in: measured")
            for name, value in MEASURED.items():
                terminal.write_line(f"{name}: {value}")


@pytest.fixture(scope="module")
def image():
    built = container.cached_image()
    MEASURED["setup.sh in the chroot"] = f"{built.setup_seconds:.1f} s"
    return built


def files_of(folder, under=""):
    return {f"{under}{p.name}": p.read_bytes() for p in folder.iterdir() if p.suffix == ".ipynb"}


def graded_in_container(image, files, scratch):
    graded = container.grade(image, files, scratch / "container")
    jsonschema.validate(graded.document, GRADESCOPE_SCHEMA)
    assert set(graded.changed) <= ALLOWED, f"the run wrote {sorted(set(graded.changed) - ALLOWED)}"
    return graded


def test_the_image_is_complete_and_its_site_directory_holds_third_party_packages_only(image):
    source, venv = image.tree / "autograder" / "source", image.tree / "autograder" / "venv"
    assert not source.stat().st_mode & 0o077, "other users than root can reach the grader's source"
    for notebook in NOTEBOOKS:
        assert (source / "build" / "expected" / f"{notebook.stem}-{grader_version()}.json").is_file()
    assert any((source / "build" / "jax-seed" / grader_version()).iterdir()), "no compiled seed"
    [site] = venv.glob("lib/python3.*/site-packages")
    # What `pip install .` or `pip install -e .` of the project would leave there.
    project = [p.name for p in site.iterdir()
               if p.name.startswith(("solutions", "autograder", "ch02_open_loop_control", "__editable__"))]
    assert not project, f"the project is in the workers' site directory: {project}"
    for path_file in site.glob("*.pth"):
        assert "/autograder/source" not in path_file.read_text(), f"{path_file.name} points at the project"


@pytest.fixture(scope="module")
def examples_in_containers(image, tmp_path_factory):
    """Each example student graded in a fresh container of the image, uploaded as a folder."""
    graded = {}
    for student in STUDENTS:
        graded[student] = graded_in_container(image, files_of(EXAMPLES / student, under="hw2/"),
                                              tmp_path_factory.mktemp(student))
        MEASURED[f"run_autograder, {student}, fresh container"] = (
            f"{graded[student].seconds:.1f} s, peak PSS {graded[student].peak_pss_mb:.0f} MB"
            f" (RSS sum {graded[student].peak_rss_mb:.0f} MB)")
    return graded


@pytest.mark.parametrize("student", STUDENTS)
def test_example_class_scores_as_in_the_normal_run(examples_in_containers, graded_examples, student):
    document = examples_in_containers[student].document
    _, normal = graded_examples
    assert document["score"] == pytest.approx(normal[student]["score"], abs=0.01)
    assert ({t["name"]: t["score"] for t in document["tests"]}
            == {t["name"]: t["score"] for t in normal[student]["tests"]})
    assert document["output"] == normal[student]["output"]  # the notes: every definition loaded as usual


def test_a_submission_fits_gradescopes_default_container(examples_in_containers):
    graded = examples_in_containers["full_marks"]
    assert graded.peak_pss_mb < MEMORY_MB, f"peak {graded.peak_pss_mb:.0f} MB:\n{graded.breakdown}"
    [grader] = [seen for seen in graded.processes.values() if "-m autograder gradescope" in seen.command]
    sandbox = [seen for seen in graded.processes.values() if "inside.py" in seen.command]
    assert sandbox and grader.oom_score_adj <= min(s.oom_score_adj for s in sandbox), \
        f"the grader is not the OOM killer's last choice: {graded.processes}"
    MEASURED["full_marks at its peak, PSS by process"] = "\n" + graded.breakdown
    MEASURED["oom_score_adj, grader / sandbox processes"] = (
        f"{grader.oom_score_adj} / {sorted({s.oom_score_adj for s in sandbox})}")


def test_workers_are_confined_inside_the_chroot(examples_in_containers):
    """The grader runs as root in the container, so the sandbox's root mode applies there:
    workers in mount namespaces of their own, as the unprivileged user."""
    graded = examples_in_containers["full_marks"]
    [grader] = [seen for seen in graded.processes.values() if "-m autograder gradescope" in seen.command]
    workers = [seen for seen in graded.processes.values() if "inside.py" in seen.command and seen.uid != 0]
    assert workers, f"no worker dropped its privileges: {graded.processes}"
    assert all(w.mount_namespace != grader.mount_namespace for w in workers)


def hostile_notebook(case):
    notebook = BY_STEM["analytic_problems"]
    source = case.source.replace("{marker}", f"/autograder/markers/{case.name}")
    for placeholder, place in PLACES.items():
        source = source.replace(placeholder, place)
    nb = fill_stubs(notebook, {name: reference_source(notebook, name) for name in case.honest})
    nb.cells.append(nbformat.v4.new_code_cell(source))
    return {notebook.filename: nbformat.writes(nb).encode()}


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_hostile_submissions_earn_nothing_in_the_container(image, case, tmp_path):
    graded = graded_in_container(image, hostile_notebook(case), tmp_path)
    scores = function_scores(graded.document)
    for function in case.zero:
        assert scores[function][0] == 0, f"{function} earned points in {case.name}"
    alone = function_scores(graded.document, isolated_only=True)
    for function in case.honest:
        assert alone[function][0] == alone[function][1] > 0, f"{function} lost points in {case.name}"


#: A Debian without Python whose distribution Python is 3.13 (as Ubuntu 24.04's is 3.12, not 3.11):
#: setup.sh must take apt's python3, and the whole grader work on it.
OTHER_PYTHON = ("trixie", "3.13")


def test_setup_sh_takes_the_distributions_python_when_it_is_not_3_11(tmp_path):
    suite, version = OTHER_PYTHON
    built = container.cached_image(suite=suite)
    MEASURED[f"setup.sh in the chroot, Debian {suite}"] = f"{built.setup_seconds:.1f} s"
    venv_python = built.tree / "autograder" / "venv" / "bin"
    assert sorted(p.name for p in venv_python.glob("python3.*")) == [f"python{version}"]
    graded = graded_in_container(built, files_of(EXAMPLES / "full_marks"), tmp_path)
    assert graded.document["score"] == 100, graded.document.get("output")
    MEASURED[f"run_autograder, full_marks, fresh container, Debian {suite}"] = f"{graded.seconds:.1f} s"

"""The submissions the grader's own tests grade, what each must score, and their sandbox results
recorded, so that the hidden tests' checks can be replayed in seconds (``make test-fast``).

``VARIANTS`` is the table of those submissions: each notebook's reference, its untouched starter,
its mutants (in rounds of at most one per function) and its alternative implementations
(``alternatives/``). :func:`verdict` says whether a graded variant scored as it must.
``tests/grader/test_grading.py`` grades them in the sandbox; ``tests/grader/test_replay.py``
grades them again from a recording: the student's side of every sandbox batch, and the
reference's expected values and times, kept in ``build/recorded/<stem>.json``.

A recording is keyed by what the sandbox was asked (the student's extracted code, the reference
and given code, the calls, the time limits), never by the grader's version: editing a check,
a tolerance or the scoring keeps it valid, and the replay then grades with the edited code.
Editing the reference, a starter, a mutant, an alternative or a test's calls makes it stale:
the replay then raises :class:`Stale`, and that notebook is recorded again, in the sandbox
(minutes), saying so: by ``test_replay.py`` (so by ``make test-fast``) where a replay meets a
missing or stale recording, or by ``python tests/recorded.py`` for every notebook.
"""
import ast
import dataclasses
import functools
import hashlib
import json
import sys
import tempfile
import time
from pathlib import Path

import nbformat

from autograder.assign.solved import fill_stubs, reference_source, solve_notebook
from autograder.assign.variants import mutated_notebook, rounds
from autograder.catalog import BY_STEM, NOTEBOOKS, REPO_ROOT
from autograder.grade.hidden import hidden_tests, mutants
from autograder.grade.report import write_atomic
from autograder.grade.runner import NotebookReference
from autograder.notebooks.read import code_cells
from autograder.notebooks.source import node_source
from autograder.sandbox import wire
from autograder.sandbox.batches import BatchResult, CallResult
from autograder.testing.run import run_tests
from autograder.testing.spec import Score

ALTERNATIVES = Path(__file__).parent / "grader" / "alternatives"
RECORDINGS = REPO_ROOT / "build" / "recorded"


def alternative(path):
    """What an alternative file grades: its notebook, the source of every graded function, the
    graded functions it defines, and the tests it is expected to fail with words of their message
    (``EXPECT_FAILED``).

    ``<stem>.py`` defines every graded function of notebook ``<stem>``; ``<stem>__<case>.py`` those
    that differ from the reference (the reference's stand for the others). The top-level statements
    written since the previous graded function (helpers, constants built by them) go before each,
    as a student would put them in the stub's cell; the module docstring and the imports (the
    notebook's own) are left out.

    Parameters
    ----------
    path : pathlib.Path

    Returns
    -------
    notebook : autograder.catalog.Notebook
    sources : dict
        {graded function: source to put in its stub}.
    defined : set of str
        The graded functions the file defines.
    expect : dict
        {``<function>::<test>``: words of the message it must fail with}.
    """
    notebook = BY_STEM[path.stem.split("__")[0]]
    source = path.read_text()
    sources = {name: reference_source(notebook, name) for name in notebook.graded}
    defined, pending, expect = set(), [], {}
    for node in ast.parse(source).body:
        if isinstance(node, (ast.Import, ast.ImportFrom)) or (
                isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)):
            continue
        if isinstance(node, ast.Assign) and [getattr(t, "id", None) for t in node.targets] == ["EXPECT_FAILED"]:
            expect = ast.literal_eval(node.value)
            continue
        pending.append(node_source(source, node))
        if isinstance(node, ast.FunctionDef) and node.name in notebook.graded:
            sources[node.name] = "\n".join(pending)
            defined.add(node.name)
            pending = []
    return notebook, sources, defined, expect


def alternative_files(notebook):
    """A notebook's alternatives: ``<stem>.py``, then its ``<stem>__<case>.py`` (none is found otherwise)."""
    return sorted(ALTERNATIVES.glob(f"{notebook.stem}.py")) + sorted(ALTERNATIVES.glob(f"{notebook.stem}__*.py"))


ALTERNATIVE_FILES = [path for nb in NOTEBOOKS for path in alternative_files(nb)]


@dataclasses.dataclass(frozen=True)
class Variant:
    """One submission of one notebook that the grader's tests grade.

    Parameters
    ----------
    id : str
        Unique: ``<stem>-reference``, ``<stem>-starter``, ``<stem>-round<i>``, ``<alternative file stem>``.
    kind : str
        ``reference`` (full marks), ``starter`` (zero), ``mutants`` (each mutated function loses
        points, no other isolated test does) or ``alternative`` (full marks but for ``expect``).
    stem : str
    mutants : tuple of autograder.assign.variants.Mutation
    path : pathlib.Path, optional
        The alternative's file.
    """

    id: str
    kind: str
    stem: str
    mutants: tuple = ()
    path: Path = None

    @property
    def notebook(self):
        return BY_STEM[self.stem]

    def build(self):
        """The submitted notebook (nbformat)."""
        if self.kind == "reference":
            return solve_notebook(self.notebook)
        if self.kind == "starter":
            return nbformat.read(self.notebook.source, as_version=4)
        if self.kind == "mutants":
            return mutated_notebook(self.notebook, self.mutants)
        _, sources, _, _ = alternative(self.path)
        return fill_stubs(self.notebook, sources)


VARIANTS = ([Variant(f"{nb.stem}-{kind}", kind, nb.stem) for nb in NOTEBOOKS for kind in ("reference", "starter")]
            + [Variant(f"{nb.stem}-round{i}", "mutants", nb.stem, tuple(group))
               for nb in NOTEBOOKS for i, group in enumerate(rounds(mutants(nb)))]
            + [Variant(p.stem, "alternative", p.stem.split("__")[0], path=p) for p in ALTERNATIVE_FILES])


def verdict(variant, result, tests=None):
    """Why a variant's grading is wrong, or None when it scored as it must.

    Parameters
    ----------
    variant : Variant
    result : autograder.testing.run.NotebookResult
    tests : sequence of autograder.testing.spec.Case, optional
        The tests it was graded with (default: the notebook's hidden tests).

    Returns
    -------
    str or None
    """
    failed = {t.name.split("::", 1)[1]: t.output for t in result.tests if not t.passed}
    if variant.kind == "reference":
        if failed or not result.score == result.max_score > 0:
            return f"the reference lost points: {failed}"
    elif variant.kind == "starter":
        if result.score != 0 or not all("Failed" in t.output for t in result.tests):
            return f"the untouched starter scored {result.score}"
    elif variant.kind == "alternative":
        _, _, _, expect = alternative(variant.path)
        if set(failed) != set(expect):
            return f"failed {sorted(failed)}, expected to fail {sorted(expect)}: {failed}"
        wrong = [key for key, words in expect.items() if words not in failed[key]]
        if wrong:
            return f"{wrong} failed without the expected words: {failed}"
    else:
        return mistakes_verdict(variant.stem, variant.mutants,
                                [(t.name.split("::", 1)[1], t.score, t.max_score) for t in result.tests], tests)
    return None


def mistakes_verdict(stem, mutants, scores, tests=None):
    """Why the scores of a notebook with mistakes are wrong, or None when each mutated function lost
    points and no isolated test of another function did.

    Parameters
    ----------
    stem : str
    mutants : sequence of autograder.assign.variants.Mutation
    scores : sequence of (str, float, float)
        ``(<function>::<test>, score, max_score)`` of every test of the notebook.
    tests : sequence of autograder.testing.spec.Case, optional
        The tests graded (default: the notebook's hidden tests).

    Returns
    -------
    str or None
    """
    isolated = {t.key: t.isolated for t in (tests or hidden_tests(BY_STEM[stem]))}
    totals = {}
    for key, score, most in scores:
        got, best = totals.get(key.split("::")[0], (0.0, 0.0))
        totals[key.split("::")[0]] = (got + score, best + most)
    mutated = {m.function: m.what for m in mutants}
    missed = [f"{function} ({what})" for function, what in mutated.items() if totals[function][0] >= totals[function][1]]
    if missed:
        return f"{', '.join(missed)} lost no points"
    leaked = [key for key, score, most in scores
              if score < most - 1e-9 and key.split("::")[0] not in mutated and isolated[key]]
    if leaked:
        return f"mistakes in {sorted(mutated)} cost points in {leaked}"
    return None


def grade_variant(variant, sandbox, reference, tests=None, from_file=True):
    """Grade one variant's notebook with the given sandbox and reference (no pictures).

    Parameters
    ----------
    variant : Variant
    sandbox : object
        ``run_batches(student, batches)`` as :class:`autograder.sandbox.session.Sandbox` has it.
    reference : autograder.testing.reference.Reference
    tests : sequence of autograder.testing.spec.Case, optional
        Default: the notebook's hidden tests.
    from_file : bool
        Grade the notebook written to a file, as a submission is (else its code cells, built
        once: a replay grades the same variants many times).

    Returns
    -------
    autograder.testing.run.NotebookResult
    """
    tests = tests or hidden_tests(variant.notebook)
    if not from_file:
        return run_tests(variant.notebook, list(_cells(variant)), tests, sandbox, reference)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / variant.notebook.filename
        nbformat.write(variant.build(), path)
        return run_tests(variant.notebook, path, tests, sandbox, reference)


@functools.lru_cache(maxsize=None)
def _cells(variant):
    return tuple(code_cells(variant.build()))


# ---- the recording -------------------------------------------------------------------------------

class Stale(LookupError):
    """The recording does not hold what this grading asks (the reference, a notebook or a call changed)."""


def _digest(data):
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def _batch_key(student, batch):
    return _digest({"student": student, "batch": batch})


def _calls_key(test):
    return _digest([[c.function, wire.encode(c.args), wire.encode(c.kwargs)] for c in test.calls])


def _encode_batch(result):
    return {"load_problems": result.load_problems,
            "cases": [[{"status": r.status, "message": r.message, "value": wire.encode(r.value),
                        "raised": r.raised, "where": r.where} for r in case]
                      for case in result.cases]}


def _decode_batch(data):
    return BatchResult(data["load_problems"], [[CallResult(r["status"], wire.decode(r["value"]), r["message"],
                                                           r.get("raised"), r.get("where"))
                                                for r in case] for case in data["cases"]])


class RecordingSandbox:
    """Passes batches on to a real sandbox and keeps what each gave, keyed by what it asked."""

    def __init__(self, sandbox, batches):
        self.sandbox, self.batches = sandbox, batches
        self.reference_sent = set()  # one submission's, as a Sandbox of its own would keep

    def run_batches(self, student, batches, until=None):
        results = self.sandbox.run_batches(student, batches, until)
        for batch, result in zip(batches, results):
            self.batches[_batch_key(student, batch)] = _encode_batch(result)
        return results


class ReplaySandbox:
    """Gives back the recorded results of each batch; :class:`Stale` for a batch never recorded."""

    def __init__(self, recording):
        self.recording = recording
        self.reference_sent = set()

    def run_batches(self, student, batches, until=None):
        keys = [_batch_key(student, batch) for batch in batches]
        missing = sum(key not in self.recording["batches"] for key in keys)
        if missing:
            raise Stale(f"{missing} of {len(keys)} sandbox batches asked were never recorded")
        return [_decode_batch(self.recording["batches"][key]) for key in keys]


class RecordedReference(NotebookReference):
    """The reference with its expected values and times as recorded, not from ``build/expected``."""

    def __init__(self, notebook, recording):
        self.notebook, self.recording = notebook, recording

    def expected(self, test):
        entry = self.recording["expected"].get(test.key)
        if entry is None or entry["calls"] != _calls_key(test):
            raise Stale(f"the calls of {self.notebook.stem}::{test.key} changed since they were recorded")
        return {int(i): wire.decode(v) for i, v in entry["values"].items()}

    def seconds(self, test):
        """As recorded (a test graded alone has its test's key, so its time, as in grading)."""
        return self.recording["expected"].get(test.key, {}).get("seconds")


def recording_path(stem):
    return RECORDINGS / f"{stem}.json"


def load_recording(stem):
    """The recording of one notebook ({"expected": ..., "batches": ...}), None when there is none."""
    try:
        return json.loads(recording_path(stem).read_text())
    except (OSError, ValueError):
        return None


def replay(variant, recording, tests=None):
    """Grade a variant from its notebook's recording: no sandbox, no expected values computed.

    Raises
    ------
    Stale
        When the recording does not hold what the grading asks.
    """
    return grade_variant(variant, ReplaySandbox(recording), RecordedReference(variant.notebook, recording), tests,
                         from_file=False)


def _passing(test):
    """The test with a check that does nothing: what the sandbox is asked does not depend on checks."""
    alone = test.alone and dataclasses.replace(test.alone, check=lambda outcome: Score(1.0))
    return dataclasses.replace(test, check=lambda outcome: Score(1.0), alone=alone)


def is_current(stem):
    """Whether the recording of a notebook holds every batch and expected value its variants ask."""
    recording = load_recording(stem)
    if recording is None:
        return False
    tests = [_passing(t) for t in hidden_tests(BY_STEM[stem])]
    try:
        for variant in VARIANTS:
            if variant.stem == stem:
                replay(variant, recording, tests)
    except Stale:
        return False
    return True


def write_recording(stem, batches):
    """Keep the batches a sandbox gave for every variant of a notebook (:class:`RecordingSandbox`),
    with the reference's values and times, in ``build/recorded/<stem>.json``."""
    notebook = BY_STEM[stem]
    reference = NotebookReference(notebook)
    expected = {test.key: {"calls": _calls_key(test), "seconds": reference.seconds(test),
                           "values": {str(i): wire.encode(v) for i, v in reference.expected(test).items()}}
                for test in hidden_tests(notebook)}
    write_atomic(recording_path(stem), json.dumps({"expected": expected, "batches": batches}))


def record(stem):
    """Grade every variant of a notebook in the sandbox and keep what the sandbox gave."""
    from autograder.grade.expected import ensure_expected, seed_path
    from autograder.sandbox.session import Sandbox

    ensure_expected()
    batches = {}
    with Sandbox(seed_cache=seed_path()) as sandbox:
        for variant in VARIANTS:
            if variant.stem == stem:  # a recorder each: a submission of its own, as in grading
                grade_variant(variant, RecordingSandbox(sandbox, batches), NotebookReference(variant.notebook))
    write_recording(stem, batches)


def record_saying_why(stem, why):
    """:func:`record`, after saying on stderr why and that it takes minutes."""
    print(f"recording {stem}'s sandbox results into {recording_path(stem)} ({why}; this runs the sandbox "
          "and takes minutes)", file=sys.stderr, flush=True)
    started = time.monotonic()
    record(stem)
    print(f"  recorded in {time.monotonic() - started:.0f} s", file=sys.stderr, flush=True)


def ensure_recordings():
    """Record every notebook whose recording is missing or stale, saying so."""
    for notebook in NOTEBOOKS:
        if not is_current(notebook.stem):
            record_saying_why(notebook.stem, "missing or stale")


if __name__ == "__main__":
    ensure_recordings()

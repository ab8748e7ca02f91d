"""The course's notebooks and the functions graded in each (the contract, as data).

Everything that needs to know which notebook holds which graded function (the
solved-notebook builder, the stub drift test, the grader) reads it from here, and
so does everything that finds what belongs to one notebook: its reference module,
its hidden tests (and the mutants they must catch), its public self-checks.
"""
from dataclasses import dataclass
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
CH02 = REPO_ROOT / "ch02"


@dataclass(frozen=True)
class Question:
    """A hand-written question, answered in a markdown cell and marked by people.

    The starter notebook tags the cell that asks it and the cell for the answer
    in their metadata: ``{"ch02": {"question": ID}}`` and ``{"ch02": {"answer": ID}}``
    with ``ID = "<notebook stem>/<key>"``.

    Parameters
    ----------
    key : str
        Unique within its notebook.
    title : str
    points : float
        Suggested points for the manual grading (the autograder's 100 are for code).
    """

    key: str
    title: str
    points: float


@dataclass(frozen=True)
class Notebook:
    """One student-facing notebook.

    Parameters
    ----------
    path : str
        Path of the starter notebook, relative to the repository root.
    reference : str
        Dotted name of the ``solutions`` module holding the reference code.
    graded : tuple of str
        Functions the student writes (stubs in the starter), graded.
    given : tuple of str
        Functions the notebook hands to the student complete; they must equal
        the reference's copy, but are not graded as the student's own work.
    written : tuple of Question
        The questions answered on paper, in markdown cells.
    hidden : str, optional
        Dotted name of the module of its hidden tests: ``TESTS``, ``MUTANTS`` (the realistic
        mistakes they must catch) and, optionally, ``FIGURES``. None for a worked example.
    checks : str, optional
        Dotted name of the module of its public self-checks (``CHECKS``; the student release
        ships it). None for a worked example.
    """

    path: str
    reference: str
    graded: tuple = ()
    given: tuple = ()
    written: tuple = ()
    hidden: str = None
    checks: str = None

    @property
    def stem(self):
        return Path(self.path).stem

    @property
    def filename(self):
        return Path(self.path).name

    @property
    def source(self):
        return REPO_ROOT / self.path

    def question_id(self, question):
        """``<stem>/<key>``: how the notebook's cells and the model answers name a question."""
        return f"{self.stem}/{question.key}"


NOTEBOOKS = (
    Notebook(
        path="ch02/exercises/unicycle_optimal_control.ipynb",
        reference="solutions.unicycle_optimal_control",
        hidden="autograder.grade.hidden.unicycle_optimal_control",
        checks="autograder.check.public.unicycle_optimal_control",
        graded=("unicycle_dynamics", "hamiltonian", "optimal_control", "noc_ode",
                "noc_trajectories", "boundary_residual", "newton_step"),
        given=("single_shooting",),
        written=(Question("part1", "Part 1 (a)-(d): the necessary optimality conditions", 10),),
    ),
    Notebook(
        path="ch02/exercises/analytic_problems.ipynb",
        reference="solutions.analytic_problems",
        hidden="autograder.grade.hidden.analytic_problems",
        checks="autograder.check.public.analytic_problems",
        graded=("extremal_curve", "min_effort_state", "min_effort_control",
                "zermelo_min_time"),
        written=(Question("problem1", "Problem 1: the Euler-Lagrange equation and its solution", 4),
                 Question("problem2", "Problem 2: Pontryagin's conditions and the minimum effort", 4),
                 Question("problem3_1", "Problem 3.1: the linear tangent law (proof)", 6),
                 Question("problem3_2", "Problem 3.2: the minimum transfer time in a uniform current", 4),
                 Question("problem4", "Problem 4: the singular arc of Dubins' car (proof)", 8)),
    ),
    Notebook(
        path="ch02/zermelos_problem.ipynb",
        reference="solutions.zermelos_problem",
        hidden="autograder.grade.hidden.zermelos_problem",
        checks="autograder.check.public.zermelos_problem",
        graded=("zermelo_direct_collocation", "zermelo_direct_shooting"),
    ),
    Notebook(
        path="ch02/free_final_time_optimal_control.ipynb",
        reference="solutions.free_final_time_optimal_control",
        hidden="autograder.grade.hidden.free_final_time_optimal_control",
        checks="autograder.check.public.free_final_time_optimal_control",
        graded=("free_final_time_double_integrator",
                "free_final_time_double_integrator_bcs"),
    ),
    Notebook(
        path="ch02/differentially_flat_planar_quadrotor.ipynb",
        reference="solutions.differentially_flat_planar_quadrotor",
        hidden="autograder.grade.hidden.differentially_flat_planar_quadrotor",
        checks="autograder.check.public.differentially_flat_planar_quadrotor",
        graded=("get_flat_output_derivatives", "plan_flat_trajectory",
                "flat_outputs_to_states_controls"),
        given=("quadrotor_dynamics",),
        written=(Question("questions", "Questions 1-4: why (x, y) are flat outputs", 8),),
    ),
)

#: The worked example: complete, nothing graded.
WORKED_EXAMPLES = (
    Notebook(path="ch02/tpbvp.ipynb", reference="solutions.tpbvp"),
)

BY_FILENAME = {nb.filename: nb for nb in NOTEBOOKS}
BY_STEM = {nb.stem: nb for nb in NOTEBOOKS}

def cell_tag(cell, role):
    """The question id a notebook cell is tagged with, as ``role`` (``"question"`` or ``"answer"``).

    Parameters
    ----------
    cell : dict
        A notebook cell (its ``metadata`` is read; a student may have mangled it).
    role : str

    Returns
    -------
    str or None
    """
    meta = cell.get("metadata", {}).get("ch02")
    tag = meta.get(role) if isinstance(meta, dict) else None
    return tag if isinstance(tag, str) else None


#: Markers that delimit the student's region inside every stub.
CODE_BEGINS = "# ---- YOUR CODE BEGINS ----"
CODE_ENDS = "# ---- YOUR CODE ENDS ----"

"""The course's notebooks and the functions graded in each (the contract, as data).

Everything that needs to know which notebook holds which graded function (the
solved-notebook builder, the stub drift test, the grader) reads it from here.
"""
from dataclasses import dataclass
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
CH02 = REPO_ROOT / "ch02"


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
    """

    path: str
    reference: str
    graded: tuple = ()
    given: tuple = ()

    @property
    def stem(self):
        return Path(self.path).stem

    @property
    def filename(self):
        return Path(self.path).name

    @property
    def source(self):
        return REPO_ROOT / self.path


NOTEBOOKS = (
    Notebook(
        path="ch02/exercises/unicycle_optimal_control.ipynb",
        reference="solutions.unicycle_optimal_control",
        graded=("unicycle_dynamics", "hamiltonian", "optimal_control", "noc_ode",
                "noc_trajectories", "boundary_residual", "newton_step"),
        given=("single_shooting",),
    ),
    Notebook(
        path="ch02/exercises/analytic_problems.ipynb",
        reference="solutions.analytic_problems",
        graded=("extremal_curve", "min_effort_state", "min_effort_control",
                "zermelo_min_time"),
    ),
    Notebook(
        path="ch02/zermelos_problem.ipynb",
        reference="solutions.zermelos_problem",
        graded=("zermelo_direct_collocation", "zermelo_direct_shooting"),
    ),
    Notebook(
        path="ch02/free_final_time_optimal_control.ipynb",
        reference="solutions.free_final_time_optimal_control",
        graded=("free_final_time_double_integrator",
                "free_final_time_double_integrator_bcs"),
    ),
    Notebook(
        path="ch02/differentially_flat_planar_quadrotor.ipynb",
        reference="solutions.differentially_flat_planar_quadrotor",
        graded=("get_flat_output_derivatives", "plan_flat_trajectory",
                "flat_outputs_to_states_controls"),
        given=("quadrotor_dynamics",),
    ),
)

#: The worked example: complete, nothing graded.
WORKED_EXAMPLES = (
    Notebook(path="ch02/tpbvp.ipynb", reference="solutions.tpbvp"),
)

BY_FILENAME = {nb.filename: nb for nb in NOTEBOOKS}
BY_STEM = {nb.stem: nb for nb in NOTEBOOKS}

#: Markers that delimit the student's region inside every stub.
CODE_BEGINS = "# ---- YOUR CODE BEGINS ----"
CODE_ENDS = "# ---- YOUR CODE ENDS ----"

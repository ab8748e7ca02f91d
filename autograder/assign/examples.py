"""Build the example class in ``examples/submissions``: what ``make grade`` grades out of the box.

Four students: one handing in the solved notebooks, one the untouched
starters, one with realistic mistakes in several functions, and one who
handed in only some notebooks. Everything is built from the starters, the
reference and the hidden tests' mutants, never edited by hand.
"""

import nbformat

from . import fresh_folder
from ..catalog import BY_STEM, NOTEBOOKS
from ..grade.hidden import mutants
from .solved import solve_notebook
from .variants import mutated_notebook

#: The mistakes of the example student ``realistic_mistakes``: (notebook stem, mistake).
MISTAKES = (
    ("analytic_problems", "costate integrated the wrong way"),
    ("analytic_problems", "current pushing the wrong way"),
    ("free_final_time_optimal_control", "Hamiltonian condition scaled by t_f as printed in the chapter"),
    ("differentially_flat_planar_quadrotor", "derivatives not rescaled to normalised time"),
    ("unicycle_optimal_control", "free-final-time condition H(T) = alpha"),
    ("zermelos_problem", "control bound ignored"),
)

#: The notebooks that ``partial_submission`` handed in.
PARTIAL = ("analytic_problems", "differentially_flat_planar_quadrotor")


def _mistakes_by_notebook():
    chosen = {}
    for stem, what in MISTAKES:
        mutation = next(m for m in mutants(BY_STEM[stem]) if m.what == what)
        chosen.setdefault(stem, []).append(mutation)
    return chosen


def example_notebooks():
    """Every example notebook: (student, notebook, nbformat node).

    Returns
    -------
    list of tuple
    """
    mistakes = _mistakes_by_notebook()
    out = []
    for notebook in NOTEBOOKS:
        solved = solve_notebook(notebook)
        out.append(("full_marks", notebook, solved))
        out.append(("untouched_starters", notebook, nbformat.read(notebook.source, as_version=4)))
        out.append(("realistic_mistakes", notebook,
                    mutated_notebook(notebook, mistakes.get(notebook.stem, []))))
        if notebook.stem in PARTIAL:
            out.append(("partial_submission", notebook, solved))
    return out


def build_examples(out_dir):
    """Write the example class under ``out_dir`` (replacing what was there).

    Parameters
    ----------
    out_dir : str or pathlib.Path

    Returns
    -------
    list of pathlib.Path
        The notebooks written.
    """
    out_dir = fresh_folder(out_dir)
    written = []
    for student, notebook, nb in example_notebooks():
        path = out_dir / student / notebook.filename
        path.parent.mkdir(parents=True, exist_ok=True)
        nbformat.write(nb, path)
        written.append(path)
    return written



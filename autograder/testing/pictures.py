"""Draw feedback figures off screen and turn them into PNG data URIs."""
import base64
import functools
import io

import numpy as np

from .budget import OverBudget, within
from .compare import as_array
from .outcome import Outcome
from .reference import MissingExpected

#: Most numbers a picture draws from a student's values; more are not drawn (drawing is C code
#: that a time budget interrupts only once it returns).
MAX_DRAWN = 200_000


@functools.cache
def pyplot():
    """matplotlib's pyplot, drawing off screen; imported by the first picture drawn (Gradescope's
    runs draw none, and importing it costs a second of CPU time).

    Returns
    -------
    module
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot
    return matplotlib.pyplot


def _numbers(value):
    """How many numbers a decoded value holds."""
    if isinstance(value, (tuple, list)):
        return sum(_numbers(v) for v in value)
    if isinstance(value, np.polynomial.Polynomial):
        return value.coef.size
    array = as_array(value)
    return 0 if array is None else array.size


def png_data_uri(figure):
    """A matplotlib figure as a ``data:image/png;base64,...`` URI (the figure is closed)."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=80, bbox_inches="tight")
    pyplot().close(figure)
    return "data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode()


def draw_all(figures, tests, results, reference):
    """The pictures whose test ran, as (title, data URI); pictures of malformed values are skipped,
    and so are those of values too large to draw or that take longer than the figure's budget.

    Parameters
    ----------
    figures : sequence of autograder.testing.spec.Figure
    tests : dict of str to autograder.testing.spec.Case
        Tests by ``<function>::<name>``.
    results : dict of str to list of CallResult
        The student's results, by the same key.
    reference : autograder.testing.reference.Reference
        The run's reference, for the reference's curves.

    Returns
    -------
    list of (str, str)
    """
    pictures, plt = [], pyplot()
    for figure in figures:
        if figure.test not in results or sum(_numbers(r.value) for r in results[figure.test]) > MAX_DRAWN:
            continue
        try:
            with within(figure.budget):
                test = tests[figure.test]
                outcome = Outcome(test, results[figure.test], reference.expected(test))
                drawn = figure.draw(outcome, plt.subplots)
                if drawn is not None:
                    pictures.append((figure.title, png_data_uri(drawn)))
        except MissingExpected:  # the grader's fault, not a student's undrawable value
            raise
        except (Exception, OverBudget):  # the student's values cannot be drawn: no picture, nothing else lost
            plt.close("all")
    return pictures

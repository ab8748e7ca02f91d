"""What a check sees: the student's results, and the reference's for the same calls."""
from dataclasses import dataclass, field

from .reference import MissingExpected
from .spec import Result


@dataclass
class Outcome:
    """The student's results for one case, beside the reference's values computed beforehand.

    Parameters
    ----------
    test : autograder.testing.spec.Case
    student : list of autograder.sandbox.batches.CallResult
    expected : dict, optional
        The reference's values by call index (``Reference.expected``); empty for a case whose
        check needs none (a public check, a case's ``alone`` form).
    """

    test: object
    student: list
    expected: dict = field(default_factory=dict)

    def reference(self, index):
        """The reference's value for call ``index``.

        Raises
        ------
        MissingExpected
            When it was not computed beforehand: the grader's fault, reported as such.
        """
        try:
            return self.expected[index]
        except KeyError:
            raise MissingExpected(f"no expected value for call {index} of {self.test.key}") from None

    def args(self, index):
        """The arguments of call ``index`` as the student's function received them."""
        call = self.test.calls[index]
        return [self._student_arg(a) for a in call.args]

    def _student_arg(self, arg):
        return arg.take(self.student[arg.call].value) if isinstance(arg, Result) else arg

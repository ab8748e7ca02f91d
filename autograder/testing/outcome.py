"""What a check sees: the student's results, and the reference's for the same calls."""
from dataclasses import dataclass, field

from .spec import Result


@dataclass
class Outcome:
    """The student's results for one test, with the reference's computed on demand.

    Parameters
    ----------
    test : autograder.testing.spec.Test
    student : list of autograder.sandbox.batches.CallResult
    reference_module : module
        The ``solutions`` module of the notebook.
    expected : dict, optional
        The reference's values computed beforehand, by call index.
    """

    test: object
    student: list
    reference_module: object
    expected: dict = field(default_factory=dict)
    _reference: dict = field(default_factory=dict)

    def reference(self, index):
        """The reference's value for call ``index`` (cached)."""
        if index in self.expected:
            return self.expected[index]
        if index not in self._reference:
            call = self.test.calls[index]
            args = [self._resolve(a) for a in call.args]
            kwargs = {k: self._resolve(v) for k, v in call.kwargs.items()}
            self._reference[index] = getattr(self.reference_module, call.function)(*args, **kwargs)
        return self._reference[index]

    def _resolve(self, arg):
        if isinstance(arg, Result):
            value = self.reference(arg.call)
            for i in arg.item:
                value = value[i]
            return value
        return arg

    def args(self, index):
        """The arguments of call ``index`` as the student's function received them."""
        call = self.test.calls[index]
        return [self._student_arg(a) for a in call.args]

    def _student_arg(self, arg):
        if isinstance(arg, Result):
            value = self.student[arg.call].value
            for i in arg.item:
                value = value[i]
            return value
        return arg

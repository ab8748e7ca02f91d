"""Argument parsing for the autograder's commands; each command's work lives in its own package."""
import argparse
import importlib.util
import sys


def _assign(args):
    from .assign.examples import build_examples
    from .assign.gradescope import build_gradescope_zip
    from .assign.release import build_student_release
    from .assign.solved import build_solved
    build = {"solved": build_solved, "examples": build_examples, "student": build_student_release,
             "gradescope": build_gradescope_zip}
    for path in build[args.what](args.out):
        print(path)
    return 0


def _grade(args):
    from pathlib import Path

    from .grade.batch import grade_all
    submissions = Path(args.submissions)
    if not submissions.is_dir():
        print(f"error: {submissions} is not a folder of submissions", file=sys.stderr)
        return 2
    if args.jobs is not None and args.jobs < 1:
        print("error: --jobs must be at least 1", file=sys.stderr)
        return 2
    from .sandbox.session import confinement
    mode, reason = confinement()
    if mode == "none" and not args.unconfined:
        print(f"error: student code cannot be confined on this machine ({reason}); --unconfined grades "
              "anyway, running every submission with your own permissions (trusted submissions only)",
              file=sys.stderr)
        return 2
    rows = grade_all(submissions, args.out, jobs=args.jobs, regrade=args.regrade)
    print(f"graded {len(rows)} submissions into {Path(args.out) / 'grades.csv'} (confinement: {mode})")
    return 0


def _gradescope(args):
    from .grade.gradescope import run_gradescope
    document = run_gradescope(args.root)
    print(f"score {document['score']:.2f}; results in {args.root}/results/results.json")
    return 0


def _check(args):
    from .catalog import BY_FILENAME
    from .check.selfcheck import report, self_check
    if args.notebook.split("/")[-1] not in BY_FILENAME:
        print(f"error: {args.notebook} is not one of the graded notebooks "
              f"({', '.join(sorted(BY_FILENAME))})", file=sys.stderr)
        return 2
    print(report(self_check(args.notebook)))
    return 0


def build_parser():
    """The parser for every subcommand.

    Returns
    -------
    argparse.ArgumentParser
    """
    parser = argparse.ArgumentParser(prog="python -m autograder",
                                     description="Chapter 2 exercises: build, grade and check notebooks.")
    commands = parser.add_subparsers(dest="command", required=True)
    if importlib.util.find_spec("autograder.grade") is None:  # the student release
        _add_check(commands)
        return parser

    assign = commands.add_parser("assign", help="build the versions of the notebooks that are handed out")
    assign.add_argument("what", choices=["solved", "examples", "student", "gradescope"],
                        help="solved: every stub replaced by the reference; "
                             "examples: the example class that make grade grades; "
                             "student: the release handed to students; "
                             "gradescope: the autograder zip for Gradescope")
    assign.add_argument("out", help="folder to write into (mirrors the repository layout)")
    assign.set_defaults(run=_assign)

    grade = commands.add_parser("grade", help="grade a folder of submissions")
    grade.add_argument("submissions", help="folder holding one folder per student")
    grade.add_argument("--out", default="grades", help="where grades.csv and per-student results go")
    grade.add_argument("--jobs", type=int, default=None, help="students graded at once (default: cores)")
    grade.add_argument("--regrade", action="store_true",
                       help="grade again students whose current results are already there")
    grade.add_argument("--unconfined", action="store_true",
                       help="grade even where student code cannot be confined (no namespaces): "
                            "it then runs with your permissions, so only for trusted submissions")
    grade.set_defaults(run=_grade)

    gradescope = commands.add_parser("gradescope", help="grade ROOT/submission (inside Gradescope)")
    gradescope.add_argument("--root", default="/autograder", help="Gradescope's autograder folder")
    gradescope.set_defaults(run=_gradescope)

    _add_check(commands)
    return parser


def _add_check(commands):
    check = commands.add_parser("check", help="self-check one notebook with the public checks")
    check.add_argument("notebook", help="path to your notebook, e.g. ch02/zermelos_problem.ipynb")
    check.set_defaults(run=_check)


def main(argv=None):
    """Run one command and return its exit status.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
    """
    args = build_parser().parse_args(argv)
    return args.run(args)

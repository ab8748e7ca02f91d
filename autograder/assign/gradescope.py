"""Build ``dist/autograder.zip`` to Gradescope's autograder specification.

The archive's root holds ``setup.sh`` (run once, as root, when Gradescope
builds its image), ``run_autograder`` (run for every submission, in a fresh
container of that image), ``requirements.txt`` and the project's source, which
Gradescope unpacks into ``/autograder/source``.

The image it makes::

    /autograder/venv            the third-party packages only: the one site
                                directory a sandboxed worker sees
    /autograder/source          the grader and the reference, run from here
    /autograder/source/build    reference values, compiled JAX seed and
                                matplotlib's font cache, made by setup.sh

so that the first submission graded in a fresh container does only its own work.
"""
import zipfile
from pathlib import Path

from ..catalog import NOTEBOOKS, REPO_ROOT
from .release import requirements

SOURCE = ("pyproject.toml", "autograder", "solutions", "ch02")

SETUP = """\
#!/usr/bin/env bash
# Gradescope runs this once, as root, when it builds the autograder image (Ubuntu or Debian).
# It needs Python 3.11, 3.12 or 3.13 with its venv module, taken from the image or else from
# apt, and the package index (pypi.org) for the third-party packages of requirements.txt.
set -euo pipefail
SOURCE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
VENV="${AUTOGRADER_VENV:-$(dirname "$SOURCE")/venv}"
trap 'echo "setup.sh: failed at line $LINENO: $BASH_COMMAND" >&2' ERR

fits() {  # a supported Python with venv and ensurepip (Debian and Ubuntu ship them apart)
    "$1" -c 'import sys, venv, ensurepip; sys.exit(not (3, 11) <= sys.version_info[:2] <= (3, 13))' \
        2>/dev/null
}
python_found() {
    for candidate in python3 python3.13 python3.12 python3.11; do
        if command -v "$candidate" >/dev/null && fits "$candidate"; then
            PYTHON="$candidate"
            return 0
        fi
    done
    return 1
}
if ! python_found && command -v apt-get >/dev/null; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    # The distribution's own Python (Debian 12: 3.11, Ubuntu 24.04: 3.12), else 3.11 (Ubuntu 22.04).
    apt-get install -y -qq python3 python3-venv >/dev/null || true
    python_found || apt-get install -y -qq python3.11 python3.11-venv >/dev/null || true
fi
if ! python_found; then
    echo "setup.sh: needs Python 3.11, 3.12 or 3.13 with its venv module" \
         "(on Debian or Ubuntu: apt-get install python3 python3-venv, or python3.11 python3.11-venv);" \
         "found: $(command -v python3 >/dev/null && python3 --version 2>&1 || echo 'no python3')" >&2
    exit 1
fi
echo "setup.sh: $("$PYTHON" --version) at $(command -v "$PYTHON"), packages into $VENV"

# Third-party packages only: the project stays in $SOURCE, out of the site directory
# that the sandbox shows to student code.
"$PYTHON" -m venv "$VENV"
"$VENV/bin/python" -m pip install --quiet --upgrade pip
if ! "$VENV/bin/python" -m pip install --quiet --prefer-binary -r "$SOURCE/requirements.txt"; then
    echo "setup.sh: pip could not install requirements.txt from the package index" \
         "(network, or no wheel for $("$PYTHON" --version)?)" >&2
    exit 1
fi

# What every submission would otherwise make again: byte code of the grader, matplotlib's
# font cache, the reference's values and jax's compiled operations (build/).
cd "$SOURCE"
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MPLBACKEND=Agg MPLCONFIGDIR="$SOURCE/build/matplotlib"
"$VENV/bin/python" -m compileall -q autograder solutions
"$VENV/bin/python" -c 'import matplotlib.pyplot'
"$VENV/bin/python" -c 'from autograder.grade.expected import ensure_expected; ensure_expected()'
# For root only (the grader): a worker, unprivileged, could not reach it even outside its own
# mount namespace (a container without the privilege to make one). The folder only: the files
# keep their modes, so the copies the sandbox makes of its own code and of ch02/utils.py stay
# readable to the worker.
chmod go-rwx "$SOURCE"
echo "setup.sh: done"
"""

RUN = """\
#!/usr/bin/env bash
# Gradescope runs this for every submission, from /autograder; AUTOGRADER_ROOT and
# AUTOGRADER_PYTHON let the project's tests run it on a stand-in for /autograder.
set -euo pipefail
ROOT="${AUTOGRADER_ROOT:-/autograder}"
PY="${AUTOGRADER_PYTHON:-$ROOT/venv/bin/python}"
cd "$ROOT/source"
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MPLBACKEND=Agg MPLCONFIGDIR="$ROOT/source/build/matplotlib"
exec "$PY" -m autograder gradescope --root "$ROOT"
"""


def _add(archive, path, name, mode=0o644):
    info = zipfile.ZipInfo(name, date_time=(2026, 1, 1, 0, 0, 0))  # fixed: the same tree, the same zip
    info.external_attr = (mode | 0o100000) << 16
    info.compress_type = zipfile.ZIP_DEFLATED
    archive.writestr(info, path.read_bytes() if isinstance(path, Path) else path)


def manual_questions():
    """How to pair the autograder with the hand-written questions on Gradescope (markdown).

    Returns
    -------
    str
    """
    rows = "\n".join(f"| {nb.filename} | {q.title} | {q.points:g} |" for nb in NOTEBOOKS for q in nb.written)
    return (
        "# The hand-written questions\n\n"
        "The autograder's 100 points are for code. Add the questions below to the same programming\n"
        "assignment as manually graded questions (Edit Outline: one question each, with these points),\n"
        "so that one submission of the notebooks is graded twice: by `run_autograder` for the code and\n"
        "by people for the answers, which students write in the notebooks' tagged answer cells.\n"
        "Graders read them in the submitted notebooks; `make grade` on the downloaded submissions also\n"
        "writes every student's answer to one question on one page, `grades/written/<notebook>.<key>.html`,\n"
        "after the model answer and the rubric.\n\n"
        "| notebook | question | points |\n| --- | --- | --- |\n" + rows + "\n")


def build_gradescope_zip(target):
    """Write the Gradescope autograder archive.

    Parameters
    ----------
    target : str or pathlib.Path
        The ``.zip`` to write.

    Returns
    -------
    list of str
        The archive's member names.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(target, "w") as archive:
        _add(archive, SETUP, "setup.sh", 0o755)
        _add(archive, RUN, "run_autograder", 0o755)
        # The students' own environment (their notebooks import IPython's display, say), not nbconvert.
        _add(archive, requirements(), "requirements.txt")
        _add(archive, manual_questions(), "MANUAL_QUESTIONS.md")
        for top in SOURCE:
            root = REPO_ROOT / top
            files = [root] if root.is_file() else sorted(
                p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts)
            for path in files:
                _add(archive, path, path.relative_to(REPO_ROOT).as_posix())
        return archive.namelist()

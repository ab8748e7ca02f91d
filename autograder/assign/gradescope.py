"""Build ``dist/autograder.zip`` to Gradescope's autograder specification.

The archive's root holds ``setup.sh`` (run once when Gradescope builds its
image: Python 3.11 and a virtual environment with the project), the
``run_autograder`` script (run per submission) and the project's source,
which Gradescope unpacks into ``/autograder/source``.
"""
import zipfile
from pathlib import Path

from ..catalog import REPO_ROOT

SOURCE = ("pyproject.toml", "autograder", "solutions", "ch02")

SETUP = """\
#!/usr/bin/env bash
# Gradescope runs this once, as root, when it builds the autograder image.
set -euo pipefail
cd /autograder/source
if ! command -v python3.11 >/dev/null; then
    apt-get update
    apt-get install -y python3.11 python3.11-venv
fi
python3.11 -m venv .venv
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet .
"""

RUN = """\
#!/usr/bin/env bash
# Gradescope runs this for every submission; AUTOGRADER_ROOT and AUTOGRADER_PYTHON
# let the project's tests run it on a stand-in for /autograder.
set -euo pipefail
ROOT="${AUTOGRADER_ROOT:-/autograder}"
PY="${AUTOGRADER_PYTHON:-$ROOT/source/.venv/bin/python}"
cd "$ROOT/source"
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1
exec "$PY" -m autograder gradescope --root "$ROOT"
"""


def _add(archive, path, name, mode=0o644):
    info = zipfile.ZipInfo(name, date_time=(2026, 1, 1, 0, 0, 0))  # fixed: the same tree, the same zip
    info.external_attr = (mode | 0o100000) << 16
    info.compress_type = zipfile.ZIP_DEFLATED
    archive.writestr(info, path.read_bytes() if isinstance(path, Path) else path)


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
        for top in SOURCE:
            root = REPO_ROOT / top
            files = [root] if root.is_file() else sorted(
                p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts)
            for path in files:
                _add(archive, path, path.relative_to(REPO_ROOT).as_posix())
        return archive.namelist()

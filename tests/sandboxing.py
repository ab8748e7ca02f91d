"""Run the grader in each confinement mode, and in each way the project is installed.

Modes: ``root`` (the test runs as root) and ``user namespace`` (the grader runs
as an unprivileged uid: when the test runs as root it drops to ``UID`` itself).
The interpreter lives under /root (mode 700), so an unprivileged command runs in
a mount namespace of its own where a world-readable tmpfs covers /root with
/root/.pyenv bound back into it; nothing changes outside that namespace.
"""
import ctypes
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import pytest

from autograder.assign.gradescope import build_gradescope_zip
from autograder.catalog import REPO_ROOT
from autograder.grade.expected import ensure_expected
from autograder.sandbox import confine
from autograder.sandbox.session import confinement

UID = 1000
MODES = (confine.ROOT, confine.USER_NAMESPACE)
CLONE_NEWNS, MS_BIND, MS_REC, MS_PRIVATE, MNT_DETACH = 0x00020000, 4096, 16384, 1 << 18, 2
TOKEN = "GRADER_API_TOKEN"


def _become_unprivileged():
    libc = ctypes.CDLL(None, use_errno=True)

    def check(result, what):
        if result != 0:
            raise OSError(ctypes.get_errno(), what)

    check(libc.unshare(CLONE_NEWNS), "unshare")
    check(libc.mount(None, b"/", None, ctypes.c_ulong(MS_REC | MS_PRIVATE), None), "private")
    park = tempfile.mkdtemp()
    check(libc.mount(b"/root/.pyenv", park.encode(), None, ctypes.c_ulong(MS_BIND | MS_REC), None), "park")
    check(libc.mount(b"tmpfs", b"/root", b"tmpfs", ctypes.c_ulong(0), b"mode=755,size=1m"), "cover /root")
    os.mkdir("/root/.pyenv")
    check(libc.mount(park.encode(), b"/root/.pyenv", None, ctypes.c_ulong(MS_BIND | MS_REC), None), "pyenv")
    check(libc.umount2(park.encode(), MNT_DETACH), "unpark")
    os.rmdir(park)
    os.setgroups([])
    os.setgid(UID)
    os.setuid(UID)


def require(mode):
    """Skip (saying why) when this machine cannot run the grader in ``mode``."""
    if mode == confine.ROOT and os.geteuid() != 0:
        pytest.skip("the root mode needs the tests to run as root")
    if mode == confine.USER_NAMESPACE and os.geteuid() != 0 and confinement()[0] != mode:
        pytest.skip(f"no unprivileged user namespaces here: {confinement()[1]}")


def require_confinement():
    """Skip (saying why) when workers cannot be confined here at all: ``grade`` then refuses to run."""
    mode, reason = confinement()
    if mode == confine.NONE:
        pytest.skip(f"the grade command refuses to run unconfined, and this machine cannot confine: {reason}")


def run_as(mode, argv, **kwargs):
    """``subprocess.run(argv, **kwargs)`` as root, or as an unprivileged user."""
    drop = mode == confine.USER_NAMESPACE and os.geteuid() == 0
    return subprocess.run(argv, preexec_fn=_become_unprivileged if drop else None, **kwargs)


def scratch_folder():
    """A new folder under /tmp that the unprivileged user can use (pytest's are root's, mode 700)."""
    folder = Path(tempfile.mkdtemp(prefix="ch02-confinement-", dir="/tmp"))
    folder.chmod(0o755)
    if os.geteuid() == 0:
        os.chown(folder, UID, UID)
    return folder


def grader_environment(scratch):
    """What the grader runs with: a secret the students must never see, temporary files in ``scratch``."""
    (scratch / "tmp").mkdir(exist_ok=True)
    if os.geteuid() == 0:
        os.chown(scratch / "tmp", UID, UID)
    return {"PATH": "/usr/bin:/bin", "MPLBACKEND": "Agg", "PYTHONDONTWRITEBYTECODE": "1",
            "TMPDIR": str(scratch / "tmp"), "HOME": str(scratch), TOKEN: f"secret-{scratch.name}"}


def leftover_processes(scratch):
    """Processes still running as a worker's uid (root mode) or started from ``scratch``'s zygotes."""
    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            uid = os.stat(f"/proc/{pid}").st_uid
            command = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if confine.UID_BASE <= uid < confine.UID_BASE + confine.UID_SPAN or str(scratch) in command:
            found.append(f"{pid} (uid {uid}): {command[:200]}")
    return found


def editable():
    """The development checkout (an editable install): ``(python, checkout)``."""
    ensure_expected()
    return sys.executable, REPO_ROOT


def non_editable(folder):
    """The project installed as Gradescope's setup.sh installs it: ``(python, source)``.

    The autograder zip is unpacked into ``folder/autograder/source`` and the project
    installed from it, not editable (``pip install .``), into a venv of its own whose
    third-party packages come from the development venv (a .pth file): its
    site-packages then holds the project's ``solutions`` and ``autograder``, as on
    Gradescope. The grader runs from the source folder, as ``run_autograder`` runs it.
    """
    ensure_expected()
    archive = folder / "autograder.zip"
    build_gradescope_zip(archive)
    source, unpacked = folder / "autograder" / "source", folder / "build-copy"
    for target in (source, unpacked):
        with zipfile.ZipFile(archive) as z:
            z.extractall(target)
    shutil.copytree(REPO_ROOT / "build" / "expected", source / "build" / "expected")
    shutil.copytree(REPO_ROOT / "build" / "jax-seed", source / "build" / "jax-seed")
    venv = source / ".venv"
    base = Path(sys.base_prefix) / "bin" / f"python{sys.version_info.major}.{sys.version_info.minor}"
    subprocess.run([str(base), "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    # setup.sh's `pip install .` (pip of the development venv, for a venv without pip; the build in a copy)
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--quiet", "--no-deps",
                    str(unpacked)], check=True, capture_output=True)
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True).stdout.strip())
    assert (site / "solutions" / "analytic_problems.py").is_file()  # as on Gradescope
    shared = [p for p in sys.path if p.endswith("site-packages")]
    (site / "third_party.pth").write_text("\n".join(shared) + "\n")
    if os.geteuid() == 0:
        subprocess.run(["chown", "-R", f"{UID}:{UID}", str(source / "build")], check=True)
    return python, source


INSTALLS = {"editable": lambda folder: editable(), "non-editable": non_editable}

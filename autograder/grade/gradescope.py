"""Grade one Gradescope submission: ``ROOT/submission`` into ``ROOT/results/results.json``."""
import os
import stat
import tempfile
from pathlib import Path

from ..catalog import NOTEBOOKS
from ..notebooks.read import MAX_BYTES, NotebookError, open_regular
from ..sandbox.session import MEMORY_MB
from .batch import grade_one, student_folders
from .expected import ensure_expected
from .report import write_results

#: What the container holds beside a sandbox worker's tree, in MB (PSS): the grader, the zygote
#: and the worker's keeper. Measured at the peak of the full-marks example in the stand-in
#: (tests/gradescope): 179 + 104 + 48 = 331 MB; with a margin.
BESIDE_WORKER_MB = 350
#: The least a worker may hold, whatever the container: correct JAX shooting code peaks at
#: 357 MB (PSS) while it compiles (the full-marks example, measured as above).
WORKER_FLOOR_MB = 384


def _cgroup_limits():
    """The memory limits (bytes) of this process's cgroups, v2 (``memory.max``) and v1
    (``memory.limit_in_bytes``), at their own path and at the mount's root (a container's view)."""
    try:
        lines = Path("/proc/self/cgroup").read_text().splitlines()
    except OSError:
        lines = []
    for line in lines:
        _, controllers, path = line.split(":", 2)
        if controllers == "":
            places = [Path("/sys/fs/cgroup") / path.lstrip("/") / "memory.max", Path("/sys/fs/cgroup/memory.max")]
        elif "memory" in controllers.split(","):
            folder = Path("/sys/fs/cgroup/memory")
            places = [folder / path.lstrip("/") / "memory.limit_in_bytes", folder / "memory.limit_in_bytes"]
        else:
            continue
        for place in places:
            try:
                text = place.read_text().strip()
            except OSError:
                continue
            if text.isdigit():
                yield int(text)
            break


def container_memory_mb():
    """The memory this container may use, in MB: its cgroup's limit, or the machine's when smaller
    (no limit reads as ``max``, or as a huge number in cgroup v1).

    Returns
    -------
    float
    """
    with open("/proc/meminfo") as handle:
        total = next(int(line.split()[1]) * 1024 for line in handle if line.startswith("MemTotal:"))
    return min([total, *_cgroup_limits()]) / 2**20


def worker_memory_mb(container_mb):
    """The memory limit of each sandbox worker in a container of ``container_mb``: what is left
    beside the grader's own footprint, at most the usual limit, at least the floor.

    Parameters
    ----------
    container_mb : float

    Returns
    -------
    int
        Whole MB (the worker's address-space backstop is set from it).
    """
    return max(WORKER_FLOOR_MB, min(MEMORY_MB, int(container_mb - BESIDE_WORKER_MB)))


def _entries(submission):
    """Every path under ``submission`` that is not a folder (links to folders are listed, not entered)."""
    for top, folders, files in os.walk(submission):  # os.walk does not follow links
        yield from (path for path in (Path(top) / name for name in folders + files)
                    if not stat.S_ISDIR(os.lstat(path).st_mode))


def collect(submission, folder):
    """Copy the graded notebooks found anywhere under ``submission`` into ``folder``.

    Students upload files, folders or zips that Gradescope unpacks, so each
    notebook is looked up by its file name: the first regular file in sorted path
    order wins. Uploads are read as a batch reads a student's folder
    (``open_regular``: no links, pipes or devices); where the only entries of that
    name are links, the first link itself is copied, so that grading refuses it and
    says why; a file over the size limit is copied cut one byte past it, so that
    grading refuses it as too large.

    Parameters
    ----------
    submission : pathlib.Path
    folder : pathlib.Path
    """
    folder.mkdir(parents=True, exist_ok=True)
    entries = sorted(_entries(submission))
    for nb in NOTEBOOKS:
        named = [path for path in entries if path.name == nb.filename]
        for path in named:
            try:
                with open_regular(path) as handle:
                    (folder / nb.filename).write_bytes(handle.read(MAX_BYTES + 1))
                break
            except NotebookError:
                continue
        else:
            links = [path for path in named if path.is_symlink()]
            if links:
                os.symlink(os.readlink(links[0]), folder / nb.filename)


def run_gradescope(root):
    """Grade ``root/submission`` and write ``root/results/results.json``.

    Parameters
    ----------
    root : str or pathlib.Path
        Gradescope's ``/autograder`` folder (or a stand-in for tests).

    Returns
    -------
    dict
        The results document.
    """
    root = Path(root)
    container_mb = container_memory_mb()
    memory_mb = worker_memory_mb(container_mb)
    with tempfile.TemporaryDirectory(prefix="gradescope-") as scratch:
        submissions, out = Path(scratch) / "submissions", Path(scratch) / "out"
        collect(root / "submission", submissions / "student")
        ensure_expected()  # setup.sh made them: only checked here
        [student] = student_folders(submissions)
        # Gradescope shows results.json, never the feedback page: its pictures (and the class
        # page's) would only cost time.
        _, document = grade_one(student, out, pictures=False, memory_mb=memory_mb)
    document["extra_data"]["memory"] = {
        "container_mb": round(container_mb), "worker_limit_mb": memory_mb,
        "why": f"what the container holds beside the grader's own {BESIDE_WORKER_MB} MB, "
               f"between {WORKER_FLOOR_MB} and {MEMORY_MB} MB"}
    write_results(root / "results" / "results.json", document)
    return document

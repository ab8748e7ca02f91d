"""A stand-in for Gradescope's autograder container, built from nothing.

A Debian root file system made with ``debootstrap``; the autograder zip
unpacked into its ``/autograder/source`` and installed by its own
``setup.sh`` in a chroot (the image); each submission then graded by
``/autograder/run_autograder`` in a fresh copy of that image (an overlay whose
upper layer is thrown away), as Gradescope starts one container per
submission. Everything runs inside ``unshare --mount --pid``: the mounts
belong to a namespace that ends with its last process, so none outlives a
run, however it ends.

Used by ``test_container.py`` and by ``bench/benchmark.py``; needs root,
``debootstrap``, overlayfs and a reachable Debian mirror and package index.
"""
import hashlib
import json
import os
import re
import shutil
import subprocess
import threading
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

from autograder.assign.gradescope import build_gradescope_zip
from autograder.catalog import REPO_ROOT
from autograder.sandbox.session import process_tree

SUITE = "bookworm"
SOURCES = Path("/etc/apt/sources.list.d/debian.sources")
HOST_CA = Path("/etc/ssl/certs/ca-certificates.crt")
#: Where the host's CA bundle goes in the image: the image's own ca-certificates package
#: rewrites /etc/ssl/certs/ca-certificates.crt when it is installed.
CA_INSIDE = "/etc/ssl/host-ca.pem"
CACHE = REPO_ROOT / "build" / "gradescope-image"
#: The environment of every process in the container: nothing of the host's but the CA bundle.
ENVIRONMENT = {"PATH": "/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin", "HOME": "/root",
               "LANG": "C.UTF-8", "PIP_CERT": CA_INSIDE, "SSL_CERT_FILE": CA_INSIDE,
               "REQUESTS_CA_BUNDLE": CA_INSIDE, "PIP_DISABLE_PIP_VERSION_CHECK": "1"}
#: Run as the container's first process: mount the root (an overlay for a fresh copy, else the
#: tree itself, so that / is a mount point as in Docker), /proc of the new PID namespace, and a
#: /dev of its own; then chroot into it, change to $3 and run the rest of the arguments.
ENTER = r"""
set -eu
tree="$1" upper="$2" cwd="$3"; shift 3
if [ -n "$upper" ]; then
    mkdir -p "$upper/diff" "$upper/work" "$upper/root"
    mount -t overlay overlay -o "lowerdir=$tree,upperdir=$upper/diff,workdir=$upper/work" "$upper/root"
    tree="$upper/root"
else
    mount --bind "$tree" "$tree"
fi
mount -t proc -o nosuid,nodev,noexec proc "$tree/proc"
mount -t tmpfs -o nosuid,mode=755,size=64m tmpfs "$tree/dev"
device() { mknod -m 666 "$tree/dev/$1" c "$2" "$3"; }
device null 1 3; device zero 1 5; device full 1 7; device random 1 8; device urandom 1 9; device tty 5 0
mkdir -m 1777 "$tree/dev/shm"
mkdir -p "$tree/dev/pts"
mount -t devpts -o newinstance,ptmxmode=0666 devpts "$tree/dev/pts"
ln -s pts/ptmx "$tree/dev/ptmx"
ln -s /proc/self/fd "$tree/dev/fd"
exec chroot "$tree" /bin/sh -c 'cd "$0" && exec "$@"' "$cwd" "$@"
"""


def unavailable():
    """Why this machine cannot build the stand-in (None when it can)."""
    if os.geteuid() != 0:
        return "needs root (debootstrap, chroot and mounts)"
    for tool in ("debootstrap", "unshare", "chroot", "mknod"):
        if shutil.which(tool) is None:
            return f"needs {tool} (apt-get install debootstrap; .ci/run installs it)"
    if "overlay" not in Path("/proc/filesystems").read_text():
        return "needs overlayfs for the fresh copy of the image"
    return None


def mirror():
    """The Debian mirror this machine's apt uses (the first ``URIs`` that serves the suite)."""
    try:
        for stanza in SOURCES.read_text().split("\n\n"):
            fields = dict(re.findall(r"^(\w[\w-]*):\s*(.*)$", stanza, re.M))
            if SUITE in fields.get("Suites", "").split() and fields.get("URIs"):
                return fields["URIs"].split()[0]
    except OSError:
        pass
    return "http://deb.debian.org/debian"


def enter(tree, command, upper=None, cwd="/", **popen):
    """Start ``command`` in a container whose root is ``tree`` (or a fresh overlay of it).

    Parameters
    ----------
    tree : pathlib.Path
        The container's root file system.
    command : list of str
        Run inside, with ``ENVIRONMENT`` only.
    upper : pathlib.Path, optional
        A folder for a fresh copy: ``upper/diff`` receives every change, ``tree`` is untouched.
    cwd : str
        Working directory inside.
    **popen
        Passed to ``subprocess.Popen``.

    Returns
    -------
    subprocess.Popen
    """
    environment = [f"{k}={v}" for k, v in ENVIRONMENT.items()]
    return subprocess.Popen(
        ["unshare", "--mount", "--propagation", "private", "--pid", "--fork", "--kill-child",
         "sh", "-c", ENTER, "enter", str(tree), str(upper or ""), cwd, "env", "-i", *environment, *command],
        env={"PATH": "/usr/sbin:/usr/bin:/sbin:/bin"}, **popen)


def memory_kb(pid):
    """(PSS, RSS) of one process in kB, zeros when it is gone or unreadable."""
    try:
        with open(f"/proc/{pid}/smaps_rollup") as handle:
            fields = dict(line.split(":", 1) for line in handle.read().splitlines()[1:])
        return int(fields["Pss"].split()[0]), int(fields["Rss"].split()[0])
    except (OSError, KeyError, ValueError):
        return 0, 0


def cpu_seconds(pid):
    """CPU time (user and system) a process has used itself, 0 when it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return 0.0


class Seen(NamedTuple):
    """What the sampler saw of one process."""

    command: str
    oom_score_adj: int
    uid: int
    mount_namespace: str


def _seen(pid):
    command = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    if not command:
        raise ValueError("an ended process (zombie): nothing more to see")
    status = Path(f"/proc/{pid}/status").read_text()
    uid = int(re.search(r"^Uid:\s+\d+\s+(\d+)", status, re.M).group(1))  # effective
    return Seen(command, int(Path(f"/proc/{pid}/oom_score_adj").read_text()), uid,
                os.readlink(f"/proc/{pid}/ns/mnt"))


class TreeSampler(threading.Thread):
    """Samples a running process tree: the peaks of its total PSS and RSS (with each
    process's PSS at the PSS peak), its CPU time (each process's as last sampled: a process
    that ends between two samples loses at most one period), and who each process is
    (``processes``: by pid, a ``Seen`` as last sampled).

    Parameters
    ----------
    process : subprocess.Popen
    period : float
        Seconds between samples.
    memory : bool
        Sample memory too. Reading a process's smaps_rollup takes its memory map's lock and
        costs milliseconds for a JAX process: sampled 20 times a second, the full-marks
        submission took 13.5-14 s in a fresh container against 11.8 s unsampled. Timings
        are taken with ``memory=False`` (peaks then read 0).
    """

    def __init__(self, process, period=0.05, memory=True):
        super().__init__(daemon=True)
        self.process, self.period, self.memory = process, period, memory
        self.peak_pss_kb = self.peak_rss_kb = 0
        self.at_peak, self.processes, self.cpu = [], {}, {}
        self.start()

    def run(self):
        while self.process.poll() is None:
            sample = []
            for pid in process_tree(self.process.pid):
                try:
                    self.processes[pid] = _seen(pid)
                except (OSError, ValueError, AttributeError):
                    continue
                sample.append((*(memory_kb(pid) if self.memory else (0, 0)), self.processes[pid].command))
                self.cpu[pid] = max(self.cpu.get(pid, 0.0), cpu_seconds(pid))
            pss, rss = sum(s[0] for s in sample), sum(s[1] for s in sample)
            if pss > self.peak_pss_kb:
                self.peak_pss_kb, self.at_peak = pss, sorted(sample, reverse=True)
            self.peak_rss_kb = max(self.peak_rss_kb, rss)
            time.sleep(self.period)

    @property
    def cpu_seconds(self):
        """CPU time of the whole tree."""
        return sum(self.cpu.values())

    @property
    def peak_mb(self):
        """(PSS, RSS) peaks of the tree in MB."""
        return self.peak_pss_kb / 1024, self.peak_rss_kb / 1024

    def cpu_split(self):
        """CPU time by role, in s: ``grader``, ``zygote`` (the first sandbox process started),
        ``workers`` (the zygote's children: keepers and workers, and what they started), ``other``."""
        split = dict.fromkeys(("grader", "zygote", "workers", "other"), 0.0)
        zygote = next((pid for pid, seen in self.processes.items() if "inside.py" in seen.command), None)
        for pid, seconds in self.cpu.items():
            command = self.processes[pid].command
            role = ("zygote" if pid == zygote else "workers" if "inside.py" in command
                    else "grader" if "-m autograder" in command else "other")
            split[role] += seconds
        return split

    def breakdown(self):
        """The processes at the PSS peak, largest first: one line each, PSS in MB and command."""
        return "\n".join(f"{pss / 1024:6.0f} MB  {command[:100]}" for pss, _, command in self.at_peak)


@dataclass
class Image:
    """A built image: its root file system and what building it took."""

    tree: Path
    setup_seconds: float
    log: str


def _unpack(archive, target):
    """Extract a zip keeping its members' permission bits (zipfile drops them)."""
    with zipfile.ZipFile(archive) as z:
        for info in z.infolist():
            path = Path(z.extract(info, target))
            if mode := (info.external_attr >> 16) & 0o777:
                path.chmod(mode)


def build_image(where, archive=None, suite=SUITE):
    """Build the image from nothing: debootstrap, the zip in /autograder/source, its setup.sh.

    Parameters
    ----------
    where : pathlib.Path
        An empty folder; the image's root is ``where/rootfs``.
    archive : pathlib.Path, optional
        The autograder zip (default: built from this checkout).
    suite : str, optional
        The Debian release (its Python is the one setup.sh finds or installs).

    Returns
    -------
    Image
    """
    where.mkdir(parents=True, exist_ok=True)
    if archive is None:
        archive = where / "autograder.zip"
        build_gradescope_zip(archive)
    tree = where / "rootfs"
    subprocess.run(["debootstrap", "--variant=minbase", suite, str(tree), mirror()],
                   check=True, capture_output=True, timeout=600)
    # What Gradescope's harness does: the zip's contents in source/, run_autograder beside it.
    _unpack(archive, tree / "autograder" / "source")
    shutil.copy2(tree / "autograder" / "source" / "run_autograder", tree / "autograder" / "run_autograder")
    (tree / CA_INSIDE.lstrip("/")).parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(HOST_CA, tree / CA_INSIDE.lstrip("/"))
    started = time.monotonic()
    setup = enter(tree, ["bash", "/autograder/source/setup.sh"], cwd="/autograder/source",
                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    log, _ = setup.communicate(timeout=900)
    seconds = time.monotonic() - started
    if setup.returncode != 0:
        raise RuntimeError(f"setup.sh failed ({setup.returncode}):\n{log[-4000:]}")
    return Image(tree, seconds, log)


def cached_image(archive=None, suite=SUITE):
    """The image of this checkout's zip, built once and kept in ``build/gradescope-image/<suite>/``
    (keyed by the zip's contents and the mirror; images of other zips are removed).

    Parameters
    ----------
    archive : pathlib.Path, optional
        The autograder zip (default: built from this checkout into the cache).
    suite : str, optional
        The Debian release, as for :func:`build_image`.

    Returns
    -------
    Image
    """
    cache = CACHE / suite
    cache.mkdir(parents=True, exist_ok=True)
    if archive is None:
        archive = cache / "autograder.zip"
        build_gradescope_zip(archive)
    key = hashlib.sha256(archive.read_bytes() + f"{suite} {mirror()}".encode()).hexdigest()[:16]
    where, done = cache / key, cache / key / "built.json"
    if done.exists():
        record = json.loads(done.read_text())
        return Image(where / "rootfs", record["setup_seconds"], record["log"])
    for stale in cache.iterdir():
        if stale.is_dir():
            shutil.rmtree(stale)
    image = build_image(where, archive, suite)
    done.write_text(json.dumps({"setup_seconds": image.setup_seconds, "log": image.log}))
    return image


@dataclass
class Graded:
    """One submission graded in a fresh container.

    ``changed`` lists every file the run left in the container (paths relative to its
    root, besides the submission), ``processes`` what ``TreeSampler`` saw of each process,
    ``cpu_split`` its ``cpu_split()``.
    """

    document: dict
    seconds: float
    cpu_seconds: float
    cpu_split: dict
    peak_pss_mb: float
    peak_rss_mb: float
    breakdown: str
    processes: dict
    changed: list
    output: str


def grade(image, files, scratch, timeout=600, memory=True):
    """Grade one submission with ``/autograder/run_autograder`` in a fresh copy of the image.

    Parameters
    ----------
    image : Image
    files : dict
        ``{path inside /autograder/submission: bytes}``.
    scratch : pathlib.Path
        A new folder for the copy's upper layer (removed afterwards).
    timeout : float
        Seconds (Gradescope's default limit is 10 minutes).
    memory : bool
        Sample the tree's memory (see :class:`TreeSampler`: it slows what it samples).

    Returns
    -------
    Graded
    """
    submission = scratch / "diff" / "autograder" / "submission"
    for name, data in files.items():
        (submission / name).parent.mkdir(parents=True, exist_ok=True)
        (submission / name).write_bytes(data)
    try:
        started = time.monotonic()
        run = enter(image.tree, ["/autograder/run_autograder"], upper=scratch, cwd="/autograder",
                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        sampler = TreeSampler(run, memory=memory)
        output, _ = run.communicate(timeout=timeout)
        seconds = time.monotonic() - started
        sampler.join()
        diff = scratch / "diff"
        results = diff / "autograder" / "results" / "results.json"
        if run.returncode != 0 or not results.exists():
            raise RuntimeError(f"run_autograder failed ({run.returncode}):\n{output[-4000:]}")
        changed = sorted(p.relative_to(diff).as_posix() for p in diff.rglob("*")
                         if not p.is_dir() and not p.is_relative_to(submission))
        return Graded(json.loads(results.read_text()), seconds, sampler.cpu_seconds, sampler.cpu_split(),
                      *sampler.peak_mb,
                      sampler.breakdown(),
                      sampler.processes, changed, output)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)

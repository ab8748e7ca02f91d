"""Confinement of a sandbox worker: namespaces, a minimal file-system view, limits, no privileges.

Runs in the sandbox (standard library only); the grader imports it too, to find
out which confinement this machine allows (:func:`probe`).

Three modes:

``root``
    The zygote has a mount namespace of its own; each keeper (a worker's parent,
    forked from the zygote) enters new mount, PID, network and IPC namespaces;
    the worker, PID 1 of the new PID namespace, builds a root directory that
    holds only what Python needs, read-only, and a writable size-limited /tmp,
    then becomes a uid of its own (``UID_BASE`` plus the keeper's pid:
    concurrent workers never share one, so the per-user process limit is per
    student) without any capability.
``user namespace``
    Without root, where Linux allows it: the zygote's mount namespace under a
    user namespace in which the grader's uid is 0, and each keeper's under one
    more (the kernel counts the process limit per user namespace). The worker
    builds the same root, then gives up every capability, for good, before
    student code runs (uid 0 of a user namespace owns the mounts it made;
    without capabilities it can change none of them).
``none``
    No namespaces: only the resource limits. ``python -m autograder grade``
    refuses to run in this mode unless told ``--unconfined``.

In both confined modes, when the worker ends every process it started ends
with it (it is PID 1 of its namespace), and a submission's JAX compilation cache
is a tmpfs in the zygote's mount namespace, kept from one worker to the next.
"""
import ctypes
import os
import resource
import sys

CLONE_NEWNS, CLONE_NEWPID, CLONE_NEWNET, CLONE_NEWIPC, CLONE_NEWUSER = (
    0x00020000, 0x20000000, 0x40000000, 0x08000000, 0x10000000)
MS_RDONLY, MS_NOSUID, MS_NODEV, MS_NOEXEC, MS_REMOUNT, MS_BIND, MS_REC, MS_PRIVATE = (
    1, 2, 4, 8, 32, 4096, 16384, 1 << 18)
PR_CAPBSET_DROP, PR_SET_SECUREBITS, PR_SET_NO_NEW_PRIVS, PR_CAP_AMBIENT, PR_CAP_AMBIENT_CLEAR_ALL = 24, 28, 38, 47, 4
#: Securebits: uid 0 gains no capabilities by exec, and no ambient ones; locked.
SECUREBITS = 0b11000011
CAPABILITY_VERSION_3 = 0x20080522

ROOT, USER_NAMESPACE, NONE = "root", "user namespace", "none"
#: Set (to anything) to make :func:`probe` report no confinement, as a kernel without
#: namespaces would: it can only take protection away (tests of the refusal use it).
DISABLE_VARIABLE = "CH02_SANDBOX_NO_NAMESPACES"
#: As root, worker uids (and gids) are ``UID_BASE + keeper pid``: pids are below 2**22.
UID_BASE = 1_500_000_000
UID_SPAN = 1 << 22
#: Size of a worker's writable /tmp (its work folder), in MB.
WRITABLE_MB = 256
#: Size of a submission's JAX compilation cache, in MB: a whole submission fills 0.7 MB.
CACHE_MB = 64

SYSTEM_PATHS = ("/usr", "/lib", "/lib64", "/lib32", "/bin", "/sbin", "/etc")
DEVICES = ("null", "zero", "urandom", "random")
NAMESPACES = CLONE_NEWNS | CLONE_NEWPID | CLONE_NEWNET | CLONE_NEWIPC
_KNOBS = ("/proc/sys/kernel/unprivileged_userns_clone", "/proc/sys/user/max_user_namespaces",
          "/proc/sys/kernel/apparmor_restrict_unprivileged_userns")

_libc = ctypes.CDLL(None, use_errno=True)


def _check(result, what):
    if result != 0:
        errno = ctypes.get_errno()
        raise OSError(errno, f"{what}: {os.strerror(errno)}")


def _mount(source, target, fstype, flags, data=None):
    _check(_libc.mount(source and source.encode(), target.encode(), fstype and fstype.encode(),
                       ctypes.c_ulong(flags), data and data.encode()), f"mount {target}")


def _write(path, text):
    with open(path, "w") as handle:
        handle.write(text)


def _own_user_namespace(flags):
    """Unshare ``flags`` under a new user namespace in which this process's uid (and gid) is 0."""
    uid, gid = os.geteuid(), os.getegid()
    _check(_libc.unshare(CLONE_NEWUSER | flags), "unshare(CLONE_NEWUSER)")
    _write("/proc/self/setgroups", "deny")
    _write("/proc/self/uid_map", f"0 {uid} 1")
    _write("/proc/self/gid_map", f"0 {gid} 1")


def enter_zygote(mode):
    """Give the zygote a mount namespace of its own (under a user namespace without root): the
    compilation caches of the submissions are mounted there, and every keeper starts from it.

    Parameters
    ----------
    mode : str
        ``ROOT`` or ``USER_NAMESPACE``.
    """
    if mode == ROOT:
        _check(_libc.unshare(CLONE_NEWNS), "unshare")
    else:
        _own_user_namespace(CLONE_NEWNS)
    _mount(None, "/", None, MS_REC | MS_PRIVATE)


def enter(mode):
    """Enter the worker's namespaces (a keeper, child of the zygote, calls this; its next child is
    the worker, PID 1 of the new PID namespace).

    Parameters
    ----------
    mode : str
        ``ROOT`` or ``USER_NAMESPACE``.

    Returns
    -------
    tuple of int
        ``(uid, gid)`` the worker is to run as, inside its namespaces.

    Raises
    ------
    OSError
        When the kernel refuses.
    """
    if mode == ROOT:
        _check(_libc.unshare(NAMESPACES), "unshare")
        ident = UID_BASE + os.getpid() % UID_SPAN
        return ident, ident
    # A user namespace per worker: the kernel counts RLIMIT_NPROC per user namespace.
    _own_user_namespace(NAMESPACES)
    return 0, 0


def keep_cache(folder, seed, size_mb=CACHE_MB):
    """Make ``folder`` a tmpfs of ``size_mb`` holding a copy of ``seed``, unless it is one already.

    Called by a keeper in the zygote's mount namespace: the cache outlives the worker
    (the next workers of the submission find it) and never reaches the disk.

    Parameters
    ----------
    folder : str
    seed : str or None
        A folder of compiled programs to start from.
    """
    if os.path.ismount(folder):
        return
    os.makedirs(folder, exist_ok=True)
    _mount("tmpfs", folder, "tmpfs", MS_NOSUID | MS_NODEV | MS_NOEXEC, f"size={size_mb}m,mode=755")
    if seed and os.path.isdir(seed):
        import shutil
        shutil.copytree(seed, folder, dirs_exist_ok=True)


def drop_cache(folder):
    """Unmount a submission's cache (the zygote calls this when the submission is graded)."""
    if os.path.ismount(folder):
        _check(_libc.umount2(folder.encode(), 2), "umount")  # MNT_DETACH
        os.rmdir(folder)


def _trial(mode):
    """In a child process: enter the zygote's and a worker's namespaces, mount a tmpfs and take
    the worker's identity."""
    enter_zygote(mode)
    uid, gid = enter(mode)
    _mount("tmpfs", "/tmp", "tmpfs", MS_NOSUID | MS_NODEV, "size=1m")  # in the child's own mount namespace
    os.setgid(gid)
    os.setuid(uid)


def _in_child(function, *args):
    """Run ``function(*args)`` in a forked child; None if it worked, else its error's text."""
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(read)
        code = 0
        try:
            function(*args)
        except BaseException as exc:
            os.write(write, str(exc).encode()[:500])
            code = 1
        os._exit(code)
    os.close(write)
    with os.fdopen(read, "rb") as handle:
        error = handle.read().decode()
    _, status = os.waitpid(pid, 0)
    return None if status == 0 else (error or f"status {status}")


def probe():
    """Which confinement workers can get on this machine (tried in a child process).

    Returns
    -------
    tuple of str
        ``(mode, reason)``: mode is ``ROOT``, ``USER_NAMESPACE`` or ``NONE``;
        reason says why there is no confinement (empty otherwise).
    """
    if os.environ.get(DISABLE_VARIABLE):
        return NONE, f"{DISABLE_VARIABLE} is set"
    if not sys.platform.startswith("linux"):
        return NONE, f"{sys.platform} has no Linux namespaces"
    failures = []
    for mode in ((ROOT,) if os.geteuid() == 0 else ()) + (USER_NAMESPACE,):
        error = _in_child(_trial, mode)
        if error is None:
            return mode, ""
        failures.append(f"{mode}: {error}")
    knobs = []
    for path in _KNOBS:
        try:
            with open(path) as handle:
                knobs.append(f"{path[10:].replace('/', '.')} = {handle.read().strip()}")
        except OSError:
            pass
    return NONE, "; ".join(failures + knobs)


def _locked_flags(path):
    """The flags of the mount holding ``path`` that a user namespace may not clear."""
    return os.statvfs(path).f_flag & (MS_NOSUID | MS_NODEV | MS_NOEXEC)


def _mounts_under(target):
    """Mount points at or below ``target`` (from /proc/self/mountinfo)."""
    found = []
    with open("/proc/self/mountinfo") as handle:
        for line in handle:
            point = line.split()[4]
            point = point.encode().decode("unicode_escape")  # octal escapes of spaces and the like
            if point == target or point.startswith(target.rstrip("/") + "/"):
                found.append(point)
    return found


def _bind(source, root, writable=False):
    if not os.path.exists(source):
        return
    target = root + source
    if os.path.isdir(source):
        os.makedirs(target, exist_ok=True)
    else:
        os.makedirs(os.path.dirname(target), exist_ok=True)
        open(target, "a").close()
    _mount(source, target, None, MS_BIND | MS_REC)
    if not writable:  # every mount of the tree: a recursive bind brings the mounts below along, writable
        for point in _mounts_under(target):
            _mount(None, point, None, MS_REMOUNT | MS_BIND | MS_RDONLY | MS_NOSUID | _locked_flags(point))


def _hide(path, root):
    """Cover ``path`` (a folder or a file) with something empty and unreadable."""
    target = root + path
    if os.path.isdir(target):
        _mount("tmpfs", target, "tmpfs", MS_RDONLY | MS_NOSUID | MS_NODEV | MS_NOEXEC, "size=4k,mode=000")
    elif os.path.lexists(target):
        empty = root + "/.hidden"
        if not os.path.exists(empty):
            open(empty, "w").close()
            os.chmod(empty, 0)
        _mount(empty, target, None, MS_BIND)
        _mount(None, target, None, MS_REMOUNT | MS_BIND | MS_RDONLY | MS_NOSUID | _locked_flags(target))


def build_root(root, read_only, hidden=(), writable=()):
    """Make ``root`` a minimal file system and change root into it (in the new namespaces).

    The new root is read-only but for ``writable`` and /tmp, a tmpfs of
    ``WRITABLE_MB`` (the worker's work folder); the current folder becomes /tmp.

    Parameters
    ----------
    root : str
        An empty folder to build in (a tmpfs is mounted on it).
    read_only : list of str
        Folders to show read-only, besides the system's.
    hidden : list of str
        Files and folders inside those to cover with something empty and unreadable.
    writable : list of str
        Folders to show writable.
    """
    _mount(None, "/", None, MS_REC | MS_PRIVATE)
    _mount("tmpfs", root, "tmpfs", MS_NOSUID | MS_NODEV, "size=1m,mode=755")
    os.makedirs(root + "/tmp")  # first: the folders shown writable may be inside it
    _mount("tmpfs", root + "/tmp", "tmpfs", MS_NOSUID | MS_NODEV, f"size={WRITABLE_MB}m,mode=1777")
    for path in (*SYSTEM_PATHS, *read_only):
        _bind(path, root)
    for path in hidden:
        _hide(path, root)
    for path in writable:
        _bind(path, root, writable=True)
    for device in DEVICES:
        _bind(f"/dev/{device}", root, writable=True)
    os.makedirs(root + "/proc", exist_ok=True)
    _mount("proc", root + "/proc", "proc", MS_NOSUID | MS_NODEV | MS_NOEXEC)
    os.chroot(root)
    os.chdir("/")
    _mount(None, "/", None, MS_REMOUNT | MS_BIND | MS_RDONLY | MS_NOSUID | MS_NODEV)
    os.chdir("/tmp")


class _CapHeader(ctypes.Structure):
    _fields_ = [("version", ctypes.c_uint32), ("pid", ctypes.c_int)]


class _CapData(ctypes.Structure):
    _fields_ = [("effective", ctypes.c_uint32), ("permitted", ctypes.c_uint32),
                ("inheritable", ctypes.c_uint32)]


def drop_privileges(uid, gid):
    """Become ``uid``/``gid`` with no capabilities, for good (also across exec).

    Parameters
    ----------
    uid, gid : int
        Inside the worker's namespaces (0 in a user namespace: the grader's uid).
    """
    _check(_libc.prctl(PR_SET_SECUREBITS, SECUREBITS, 0, 0, 0), "securebits")
    with open("/proc/sys/kernel/cap_last_cap") as handle:
        last = int(handle.read())
    for capability in range(last + 1):
        _check(_libc.prctl(PR_CAPBSET_DROP, capability, 0, 0, 0), "drop capability")
    _check(_libc.prctl(PR_CAP_AMBIENT, PR_CAP_AMBIENT_CLEAR_ALL, 0, 0, 0), "ambient capabilities")
    if uid != 0:
        os.setgroups([])
    os.setgid(gid)
    os.setuid(uid)
    empty = (_CapData * 2)()
    _check(_libc.capset(ctypes.byref(_CapHeader(CAPABILITY_VERSION_3, 0)), empty), "capset")
    _check(_libc.prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0), "no new privileges")


class _Instruction(ctypes.Structure):
    _fields_ = [("code", ctypes.c_uint16), ("jt", ctypes.c_uint8), ("jf", ctypes.c_uint8), ("k", ctypes.c_uint32)]


class _Program(ctypes.Structure):
    _fields_ = [("len", ctypes.c_ushort), ("filter", ctypes.POINTER(_Instruction))]


#: Per machine: the audit architecture and the number of setsid(2).
SETSID = {"x86_64": (0xC000003E, 112), "aarch64": (0xC00000B7, 157)}
PR_SET_SECCOMP, SECCOMP_MODE_FILTER, SECCOMP_RET_ALLOW, SECCOMP_RET_ERRNO = 22, 2, 0x7FFF0000, 0x00050000


def stay_in_session():
    """Refuse setsid(2) to this process and its children (a seccomp filter; needs no_new_privs).

    The kernel's scheduler divides the CPU between sessions first (autogroups,
    where enabled): the keeper starts a session per worker, so a student's busy
    processes share that one's time instead of taking a share each from
    classmates graded at the same time.
    """
    arch, number = SETSID.get(os.uname().machine, (None, None))
    if arch is None:
        return
    load, equal, at_least, ret = 0x20, 0x15, 0x35, 0x06
    program = (_Instruction * 7)(
        (load, 0, 0, 4),                    # the architecture
        (equal, 0, 4, arch),                # another one: allow (its numbers differ)
        (load, 0, 0, 0),                    # the system call's number
        (at_least, 1, 0, 0x40000000),       # x32's numbers: refuse
        (equal, 0, 1, number),
        (ret, 0, 0, SECCOMP_RET_ERRNO | 1),  # EPERM
        (ret, 0, 0, SECCOMP_RET_ALLOW))
    fprog = _Program(len(program), program)
    _check(_libc.prctl(PR_SET_SECCOMP, SECCOMP_MODE_FILTER, ctypes.byref(fprog), 0, 0), "seccomp")


def prefer_as_oom_victim():
    """Under memory pressure the kernel's OOM killer takes this process (and its children) first."""
    _write("/proc/self/oom_score_adj", "1000")


#: Megabytes one file the student's processes write may hold, and how many processes (threads
#: included) they may run at once.
FILE_MB, PROCESSES = 64, 256


def set_limits(memory_mb, confined):
    """Resource limits of the student's process and everything it starts: its data segment,
    the files it writes (``FILE_MB``), no core files, and (confined) ``PROCESSES``.

    CPU time is not limited here: the grader's watchdog counts it per call, for the whole tree.

    Parameters
    ----------
    memory_mb : int
        Address space (data segment) limit.
    confined : bool
        Whether the worker has a uid (or user namespace) of its own: only then does
        the per-user process limit count this worker alone.
    """
    limits = [(resource.RLIMIT_DATA, int(memory_mb) << 20), (resource.RLIMIT_FSIZE, FILE_MB << 20),
              (resource.RLIMIT_CORE, 0)]
    if confined:
        limits.append((resource.RLIMIT_NPROC, PROCESSES))
    for which, value in limits:
        resource.setrlimit(which, (value, value))

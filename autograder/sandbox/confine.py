"""Confinement of a sandbox child: namespaces, a minimal file-system view, limits, no privileges.

Runs in the sandbox (standard library only). As root, the child gets its own
mount, PID, network and IPC namespaces and a root directory that holds only
what Python needs (the system's /usr, /lib, /etc, the interpreter and the
third-party site-packages, read-only) plus its own writable work folder and
/tmp, then drops to an unprivileged user. Being PID 1 of its namespace, when
it ends every process it started ends with it. Without root it keeps only the
resource limits.
"""
import ctypes
import os
import resource

CLONE_NEWNS, CLONE_NEWPID, CLONE_NEWNET, CLONE_NEWIPC = 0x00020000, 0x20000000, 0x40000000, 0x08000000
MS_RDONLY, MS_NOSUID, MS_NODEV, MS_REMOUNT, MS_BIND, MS_REC, MS_PRIVATE = 1, 2, 4, 32, 4096, 16384, 1 << 18

SYSTEM_PATHS = ("/usr", "/lib", "/lib64", "/lib32", "/bin", "/sbin", "/etc")
DEVICES = ("null", "zero", "urandom", "random")
UNPRIVILEGED = 65534  # nobody / nogroup

_libc = ctypes.CDLL(None, use_errno=True)


def _check(result, what):
    if result != 0:
        errno = ctypes.get_errno()
        raise OSError(errno, f"{what}: {os.strerror(errno)}")


def _mount(source, target, fstype, flags, data=None):
    _check(_libc.mount(source and source.encode(), target.encode(), fstype and fstype.encode(),
                       ctypes.c_ulong(flags), data and data.encode()), f"mount {target}")


def enter_namespaces():
    """Give the calling process new mount, network and IPC namespaces; its next child starts a
    new PID namespace. Returns False (and changes nothing) when that is not allowed."""
    if os.geteuid() != 0:
        return False
    return _libc.unshare(CLONE_NEWNS | CLONE_NEWPID | CLONE_NEWNET | CLONE_NEWIPC) == 0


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
    if not writable:
        _mount(None, target, None, MS_REMOUNT | MS_BIND | MS_RDONLY | MS_NOSUID | MS_REC)


def build_root(root, read_only, writable):
    """Make ``root`` a minimal file system and change root into it (in the new namespaces).

    Parameters
    ----------
    root : str
        An empty folder to build in (a tmpfs is mounted on it).
    read_only : list of str
        Folders to show read-only, besides the system's.
    writable : list of str
        Folders to show writable (the work folder).
    """
    _mount(None, "/", None, MS_REC | MS_PRIVATE)
    _mount("tmpfs", root, "tmpfs", MS_NOSUID | MS_NODEV, "size=64m,mode=755")
    for path in (*SYSTEM_PATHS, *read_only):
        _bind(path, root)
    for path in writable:
        _bind(path, root, writable=True)
    for device in DEVICES:
        _bind(f"/dev/{device}", root, writable=True)
    os.makedirs(root + "/proc", exist_ok=True)
    _mount("proc", root + "/proc", "proc", MS_NOSUID | MS_NODEV)
    os.makedirs(root + "/tmp", exist_ok=True)
    os.chmod(root + "/tmp", 0o1777)
    os.chroot(root)


def drop_privileges():
    """Become the unprivileged user (only root can, and must)."""
    if os.geteuid() == 0:
        os.setgroups([])
        os.setgid(UNPRIVILEGED)
        os.setuid(UNPRIVILEGED)


def set_limits(memory_mb, file_mb=64, processes=256, cpu_seconds=None):
    """Resource limits of the student's process and everything it starts."""
    limits = [(resource.RLIMIT_DATA, memory_mb << 20), (resource.RLIMIT_FSIZE, file_mb << 20),
              (resource.RLIMIT_CORE, 0)]
    if os.geteuid() == 0:  # per-user process count: only meaningful for the unprivileged user
        limits.append((resource.RLIMIT_NPROC, processes))
    if cpu_seconds:
        limits.append((resource.RLIMIT_CPU, cpu_seconds))
    for which, value in limits:
        resource.setrlimit(which, (value, value))

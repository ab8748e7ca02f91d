"""Run a command as an unprivileged user, from a test running as root.

The interpreter lives under /root (mode 700), so the command runs in a mount
namespace of its own where a world-readable tmpfs covers /root and only
/root/.pyenv is bound back into it. Nothing changes outside that namespace.
"""
import ctypes
import os
import subprocess

UID = 1000
CLONE_NEWNS, MS_BIND, MS_REC, MS_PRIVATE = 0x00020000, 4096, 16384, 1 << 18


def _become_unprivileged():
    libc = ctypes.CDLL(None, use_errno=True)

    def mount(source, target, fstype, flags, data=None):
        if libc.mount(source, target, fstype, ctypes.c_ulong(flags), data) != 0:
            raise OSError(ctypes.get_errno(), f"mount {target!r}")

    if libc.unshare(CLONE_NEWNS) != 0:
        raise OSError(ctypes.get_errno(), "unshare")
    mount(None, b"/", None, MS_REC | MS_PRIVATE)
    mount(b"/root/.pyenv", b"/tmp", None, MS_BIND | MS_REC)  # parked while /root is covered
    mount(b"tmpfs", b"/root", b"tmpfs", 0, b"mode=755,size=1m")
    os.mkdir("/root/.pyenv")
    mount(b"/tmp", b"/root/.pyenv", None, MS_BIND | MS_REC)
    libc.umount2(b"/tmp", 2)  # MNT_DETACH: /tmp is the host's again
    os.setgroups([])
    os.setgid(UID)
    os.setuid(UID)


def run_unprivileged(argv, **kwargs):
    """``subprocess.run(argv, **kwargs)`` as uid ``UID`` (the caller must be root)."""
    return subprocess.run(argv, preexec_fn=_become_unprivileged, **kwargs)

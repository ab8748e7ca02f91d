"""Load a notebook file into its code cells, with a clear message for every way it can be broken.

A submission is untrusted data: only a regular file is read, never through a
symbolic link (to a classmate's notebook, to ``/dev/zero``...), never a device
or a named pipe, never in a folder that is itself a link, and never more than
``MAX_BYTES`` of it or JSON nested deeper than ``MAX_JSON_DEPTH``.
"""
import json
import os
import stat
import warnings
from dataclasses import dataclass
from pathlib import Path

import nbformat

#: Largest notebook read (bytes). Course notebooks with their outputs are well under 1 MB.
MAX_BYTES = 20 * 1024 * 1024
#: Deepest nesting of lists and objects in a notebook's JSON (the course's notebooks: 5).
MAX_JSON_DEPTH = 100

_KINDS = {stat.S_ISDIR: "a folder", stat.S_ISFIFO: "a named pipe", stat.S_ISCHR: "a device",
          stat.S_ISBLK: "a device", stat.S_ISSOCK: "a socket"}
# The file is opened relative to its folder's descriptor where the system allows it, so that
# neither the folder nor the file can be swapped for a link between the check and the read.
_AT = os.open in os.supports_dir_fd
_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_FILE_FLAGS = os.O_RDONLY | _NOFOLLOW | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0) \
    | getattr(os, "O_BINARY", 0)
_FOLDER_FLAGS = os.O_RDONLY | _NOFOLLOW | getattr(os, "O_DIRECTORY", 0) | getattr(os, "O_CLOEXEC", 0)


class NotebookError(Exception):
    """The file cannot be read as a notebook; the message says why, for the student."""


@dataclass(frozen=True)
class CodeCell:
    """One code cell: its position among all the notebook's cells and its source text."""

    index: int
    source: str


def handed_in(path):
    """Whether anything at all is at ``path`` (a link or a pipe counts), or its folder is a link.

    Such a path is read, and refused with its reason, rather than reported as not submitted.

    Parameters
    ----------
    path : pathlib.Path

    Returns
    -------
    bool
    """
    return os.path.lexists(path) or os.path.islink(path.parent)


def _refuse_kind(name, mode):
    if stat.S_ISLNK(mode):
        raise NotebookError(f"{name} is a symbolic link; only a regular file in your own submission "
                            "folder is graded (hand in the notebook itself)")
    kind = next((k for test, k in _KINDS.items() if test(mode)), None)
    if kind is not None:
        raise NotebookError(f"{name} is {kind}, not a notebook file; only regular files are graded")


def open_regular(path):
    """Open a regular file for reading, refusing links, devices, pipes and linked folders.

    Nothing but a regular file is ever opened: ``path`` is looked at without
    following a link, opened without following one and without blocking, and
    checked again on the open descriptor. The folder holding it must not be a
    link either.

    Parameters
    ----------
    path : str or pathlib.Path

    Returns
    -------
    io.BufferedReader
        The open file (binary); close it after use.

    Raises
    ------
    NotebookError
        When it is missing, a link, not a regular file, or in a linked folder.
    """
    path = Path(path)
    name = path.name
    if path.parent.is_symlink():
        raise NotebookError(f"the folder holding {name} is a symbolic link; only a submission's own "
                            "folder is graded")
    try:
        folder = os.open(path.parent, _FOLDER_FLAGS) if _AT else None
    except OSError as exc:
        raise NotebookError(f"cannot read {name}: the folder holding it cannot be opened "
                            f"({exc.strerror})") from None
    target = name if _AT else path
    try:
        _refuse_kind(name, os.stat(target, dir_fd=folder, follow_symlinks=False).st_mode)
        fd = os.open(target, _FILE_FLAGS, dir_fd=folder)
    except OSError as exc:  # ELOOP: it became a link after the check
        raise NotebookError(f"cannot read {name}: {exc.strerror}") from None
    finally:
        if folder is not None:
            os.close(folder)
    handle = os.fdopen(fd, "rb")
    try:
        _refuse_kind(name, os.fstat(fd).st_mode)  # it became something else after the check
    except NotebookError:
        handle.close()
        raise
    return handle


def read_regular(path):
    """The bytes of a regular file (see ``open_regular``) of at most ``MAX_BYTES``.

    Parameters
    ----------
    path : str or pathlib.Path

    Returns
    -------
    bytes

    Raises
    ------
    NotebookError
        When ``open_regular`` refuses it, or it is too large.
    """
    with open_regular(path) as handle:
        raw = handle.read(MAX_BYTES + 1)  # one byte more tells a file that is too large
    if len(raw) > MAX_BYTES:
        raise NotebookError(f"{Path(path).name} is larger than {MAX_BYTES // 2**20} MB, the most a notebook "
                            "may be; clear its outputs (Kernel > Restart & Clear Output) and hand it in again")
    return raw


def _too_deep(name):
    return NotebookError(f"{name} nests its JSON more than {MAX_JSON_DEPTH} levels deep, which no "
                         "notebook does; it cannot be graded")


def _json_depth(value):
    """The deepest nesting of lists and objects in parsed JSON (without recursion)."""
    deepest, todo = 0, [(value, 1)]
    while todo:
        value, depth = todo.pop()
        if isinstance(value, (dict, list)):
            deepest = max(deepest, depth)
            todo.extend((item, depth + 1) for item in (value.values() if isinstance(value, dict) else value))
    return deepest


def read_notebook(path):
    """Read a notebook and return it as an ``nbformat.NotebookNode`` (format 4).

    Parameters
    ----------
    path : str or pathlib.Path
        The ``.ipynb`` file.

    Returns
    -------
    nbformat.NotebookNode
        The notebook, upgraded to nbformat 4 when it was older.

    Raises
    ------
    NotebookError
        When the file is missing, not a regular file (see ``read_regular``), too
        large, empty, not UTF-8, not JSON, nested too deeply, not a notebook, or
        not valid against the notebook schema.
    """
    path = Path(path)
    raw = read_regular(path)
    if not raw.strip():
        raise NotebookError(f"{path.name} is empty")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise NotebookError(f"{path.name} is not UTF-8 text (byte {exc.start})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise NotebookError(
            f"{path.name} is not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})"
        ) from None
    except RecursionError:  # the decoder gives up near the interpreter's recursion limit
        raise _too_deep(path.name) from None
    if _json_depth(data) > MAX_JSON_DEPTH:
        raise _too_deep(path.name)
    if not isinstance(data, dict) or "cells" not in data and "worksheets" not in data:
        raise NotebookError(f"{path.name} is JSON but not a Jupyter notebook (no cells)")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            nb = nbformat.reads(text, as_version=4)
            nbformat.validate(nb)
    except Exception as exc:  # nbformat raises several unrelated types
        first_line = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise NotebookError(f"{path.name} is not a valid notebook: {first_line[:200]}") from None
    return nb


def code_cells(nb):
    """The code cells of a notebook, in order.

    Parameters
    ----------
    nb : nbformat.NotebookNode

    Returns
    -------
    list of CodeCell
    """
    return [
        CodeCell(index=i, source=cell.source if isinstance(cell.source, str) else "".join(cell.source))
        for i, cell in enumerate(nb.cells)
        if cell.get("cell_type") == "code"
    ]

"""Load a notebook file into its code cells, with a clear message for every way it can be broken."""
import json
import warnings
from dataclasses import dataclass
from pathlib import Path

import nbformat


class NotebookError(Exception):
    """The file cannot be read as a notebook; the message says why, for the student."""


@dataclass(frozen=True)
class CodeCell:
    """One code cell: its position among all the notebook's cells and its source text."""

    index: int
    source: str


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
        When the file is missing, empty, not UTF-8, not JSON, not a notebook, or
        not valid against the notebook schema.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise NotebookError(f"cannot read {path.name}: {exc.strerror}") from None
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

"""Take a student's definitions out of a notebook without running its demonstration cells.

What is kept, in notebook order: imports, function and class definitions, and
the module-level assignments (constants, lambdas) that the kept definitions
read, directly or through other kept assignments. Everything else (calls,
plots, solver runs) is left out. A cell that does not parse loses only what it
defines; when a name is defined twice, the later definition wins, as it would
in a top-to-bottom run, because the chunks run in order.
"""
import ast
from dataclasses import dataclass, field

from .source import defined_names, global_reads, node_source, parse_cell

#: Longest code cell read (characters); a cell of the course's notebooks is under 5 000.
MAX_CELL_CHARS = 100_000
#: Deepest syntax tree of a cell (the course's code: under 20); far below where compiling it
#: here or in the worker runs out of stack.
MAX_TREE_DEPTH = 500
#: Most top-level statements taken from one notebook (the course's notebooks: under 100); what
#: is kept is worked out in time that grows with the square of their number.
MAX_STATEMENTS = 2000

_IMPORTS = (ast.Import, ast.ImportFrom)
_DEFINITIONS = (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef) + _IMPORTS


@dataclass(frozen=True)
class Chunk:
    """One top-level statement to run in the student's namespace.

    Parameters
    ----------
    cell : int
        Index of the notebook cell it comes from.
    line : int
        Its first line within that cell.
    names : frozenset of str
        Names it binds.
    source : str
        Its source text.
    """

    cell: int
    line: int
    names: frozenset
    source: str

    def as_dict(self):
        """The chunk as plain data for the sandbox."""
        return {"cell": self.cell, "line": self.line, "names": sorted(self.names), "source": self.source}


@dataclass
class Extraction:
    """The student's definitions, and what could not be taken.

    Parameters
    ----------
    chunks : list of Chunk
        Statements to run, in notebook order.
    problems : list of str
        One sentence per cell that could not be used, for the feedback.
    """

    chunks: list = field(default_factory=list)
    problems: list = field(default_factory=list)

    @property
    def names(self):
        """Every name some chunk defines."""
        return set().union(*(c.names for c in self.chunks)) if self.chunks else set()


def _tree_depth(tree):
    deepest, todo = 0, [(tree, 1)]
    while todo:
        node, depth = todo.pop()
        deepest = max(deepest, depth)
        todo.extend((child, depth + 1) for child in ast.iter_child_nodes(node))
    return deepest


def _parse(source):
    """A cell's tree and Python text, or why it cannot be used: the parser runs in the grader,
    so a cell's size and nesting are bounded before anything recurses over its tree."""
    if len(source) > MAX_CELL_CHARS:
        return None, "", f"is {len(source)} characters long, more than the {MAX_CELL_CHARS} a cell may have"
    try:
        tree, text, error = parse_cell(source)
    except (RecursionError, MemoryError):
        return None, "", "nests its expressions too deeply to be read"
    if error is not None:
        return None, text, f"has a syntax error (line {error.lineno}: {error.msg})"
    if _tree_depth(tree) > MAX_TREE_DEPTH:
        return None, text, f"nests its expressions more than {MAX_TREE_DEPTH} levels deep"
    return tree, text, None


def _is_plain_assignment(node):
    if isinstance(node, ast.Assign):
        targets = node.targets
    elif isinstance(node, ast.AnnAssign) and node.value is not None:
        targets = [node.target]
    else:
        return False
    return all(isinstance(n, (ast.Name, ast.Tuple, ast.List, ast.Load, ast.Store))
               for t in targets for n in ast.walk(t))


def _calls_any(node, names):
    """Whether a statement calls one of ``names`` when it runs (calls inside lambdas do not count)."""
    todo = [node]
    while todo:
        current = todo.pop()
        if isinstance(current, ast.Lambda):
            continue
        if isinstance(current, ast.Call) and isinstance(current.func, ast.Name) and current.func.id in names:
            return True
        todo.extend(ast.iter_child_nodes(current))
    return False


def extract_definitions(cells, only=None):
    """The definitions a notebook's code cells make, ready to run elsewhere.

    Parameters
    ----------
    cells : list of autograder.notebooks.read.CodeCell
    only : set of str, optional
        Keep only these functions and classes (with the imports, and the
        assignments they read); default: all of them.

    Returns
    -------
    Extraction
    """
    candidates = []  # (chunk, is_definition, names read)
    problems = []
    parsed = []
    statements = 0
    for number, cell in enumerate(cells, start=1):
        tree, text, problem = _parse(cell.source)
        if problem is None and statements + len(tree.body) > MAX_STATEMENTS:
            problem = f"takes the notebook past {MAX_STATEMENTS} top-level statements"
        if problem is not None:
            problems.append(f"code cell {number} {problem}; nothing it defines could be graded")
        else:
            statements += len(tree.body)
            parsed.append((cell, tree, text))
    # Results of the notebook's own functions (demo runs) are not constants.
    functions = {n.name for _, tree, _ in parsed for n in tree.body
                 if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))}
    for cell, tree, text in parsed:
        for node in tree.body:
            is_definition = isinstance(node, _DEFINITIONS)
            if is_definition or (_is_plain_assignment(node) and not _calls_any(node.value, functions)):
                names = frozenset(defined_names(node))
                if is_definition and only is not None and not isinstance(node, _IMPORTS) \
                        and not names & only:
                    continue
                source = node_source(text, node)
                chunk = Chunk(cell=cell.index, line=node.lineno, names=names, source=source)
                candidates.append((chunk, is_definition, global_reads(source)))

    needed = set().union(*(used for _, is_def, used in candidates if is_def)) if candidates else set()
    kept = {i for i, (_, is_def, _) in enumerate(candidates) if is_def}
    grew = True
    while grew:
        grew = False
        for i, (chunk, _, used) in enumerate(candidates):
            if i not in kept and chunk.names & needed:
                kept.add(i)
                needed |= used
                grew = True
    return Extraction(chunks=[candidates[i][0] for i in sorted(kept)], problems=problems)

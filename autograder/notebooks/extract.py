"""Take a student's definitions out of a notebook without running its demonstration cells.

What is kept, in notebook order: imports, function and class definitions, and
the module-level assignments to plain names that the kept definitions read,
directly or through other kept assignments: constants, lambdas, and values
built by the notebook's own code (``RIVER = River(M, l, v)``), which then run
when the definitions are loaded. An assignment nothing kept reads is left out
whatever it computes, so a demonstration's solver run costs no load time.
Everything else (calls, plots, loops) is left out; a left-out statement that
binds or changes a name a kept definition reads is named in the problems, with
the reason. A cell that does not parse loses only what it defines; when a name
is defined twice, the later definition wins, as it would in a top-to-bottom
run, because the chunks run in order.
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


def _touched_names(node):
    """Module-level names a statement binds (``a = ..``, ``a += ..``, loop targets) and those
    it may change in place (``a[0] = ..``, ``a.b = ..``, ``a.append(..)``), not counting nested
    scopes.

    Returns
    -------
    tuple (set of str, set of str)
    """
    names, changed, todo = set(), set(), [node]
    while todo:
        current = todo.pop()
        if isinstance(current, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda,
                                ast.ListComp, ast.SetComp, ast.DictComp, ast.GeneratorExp)):
            continue
        if isinstance(current, ast.Name) and isinstance(current.ctx, (ast.Store, ast.Del)):
            names.add(current.id)
        elif isinstance(current, (ast.Subscript, ast.Attribute)) and isinstance(current.ctx, (ast.Store, ast.Del)) \
                or isinstance(current, ast.Call) and isinstance(current.func, ast.Attribute):
            base = current.func.value if isinstance(current, ast.Call) else current.value
            while isinstance(base, (ast.Subscript, ast.Attribute)):
                base = base.value
            if isinstance(base, ast.Name):
                changed.add(base.id)
        todo.extend(ast.iter_child_nodes(current))
    return names, changed


def _left_out(number, node, text, names, readers):
    """The problem sentence for a left-out statement that touches names kept definitions read."""
    first = text.splitlines()[node.lineno - 1].strip()
    first = first if len(first) <= 60 else first[:57] + "..."
    name = sorted(names)[0]
    return (f"code cell {number}, line {node.lineno}: `{first}` is not run by the grader, which "
            f"runs only imports, definitions and assignments to plain names (`{name} = ...`); "
            f"{readers[name]} reads {name}, which may then be missing or different when it is graded")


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
            parsed.append((number, cell, tree, text))
    others = []  # (cell number, statement, text): statements never run
    for number, cell, tree, text in parsed:
        for node in tree.body:
            is_definition = isinstance(node, _DEFINITIONS)
            if not (is_definition or _is_plain_assignment(node)):
                others.append((number, node, text))
                continue
            names = frozenset(defined_names(node))
            if is_definition and only is not None and not isinstance(node, _IMPORTS) \
                    and not names & only:
                continue
            source = node_source(text, node)
            chunk = Chunk(cell=cell.index, line=node.lineno, names=names, source=source)
            candidates.append((chunk, is_definition, global_reads(source)))

    readers = {}  # name read by a kept definition -> the first definition reading it
    for chunk, is_def, used in candidates:
        if is_def:
            for name in used:
                readers.setdefault(name, ", ".join(sorted(chunk.names)))
    needed = set(readers)
    kept = {i for i, (_, is_def, _) in enumerate(candidates) if is_def}
    grew = True
    while grew:
        grew = False
        for i, (chunk, _, used) in enumerate(candidates):
            if i not in kept and chunk.names & needed:
                kept.add(i)
                needed |= used
                grew = True
    # Changing a module or a function in place (``plt.plot(..)``) is not a definition's input.
    data = set(readers) - {n for chunk, is_def, _ in candidates if is_def for n in chunk.names}
    for number, node, text in others:
        bound, changed = _touched_names(node)
        touched = bound & set(readers) | changed & data
        if touched:
            problems.append(_left_out(number, node, text, touched, readers))
    return Extraction(chunks=[candidates[i][0] for i in sorted(kept)], problems=problems)

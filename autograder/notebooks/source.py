"""Turn a code cell's text into Python that ``ast`` can parse."""
import ast
import re
import symtable

# IPython-only lines: magics (%, %%), shell escapes (!), help (? at either end).
_IPYTHON_LINE = re.compile(r"^\s*(%|!|\?)|\?\s*$")


def python_source(cell_source):
    """The cell's source with IPython-only lines blanked out.

    Lines are blanked rather than removed so that line numbers still match the
    cell. A cell that starts with a cell magic (``%%...``) is not Python at
    all and comes back empty.

    Parameters
    ----------
    cell_source : str

    Returns
    -------
    str
    """
    if cell_source.lstrip().startswith("%%"):
        return ""
    return "\n".join("" if _IPYTHON_LINE.search(line) else line
                     for line in cell_source.splitlines())


def parse_cell(cell_source):
    """Parse a cell into a module AST, or return the ``SyntaxError`` that stops it.

    Parameters
    ----------
    cell_source : str

    Returns
    -------
    tuple (ast.Module or None, str, SyntaxError or None)
        The tree, the Python source it was parsed from, and the error.
    """
    text = python_source(cell_source)
    try:
        return ast.parse(text), text, None
    except SyntaxError as exc:
        return None, text, exc
    except ValueError as exc:  # null bytes in the source
        return None, text, SyntaxError(str(exc))


def node_source(text, node):
    """The exact source lines of a top-level statement, decorators included.

    Parameters
    ----------
    text : str
        The source the node was parsed from.
    node : ast.stmt

    Returns
    -------
    str
    """
    lines = text.splitlines()
    first = min([node.lineno] + [d.lineno for d in getattr(node, "decorator_list", [])])
    return "\n".join(lines[first - 1:node.end_lineno]) + "\n"


def defined_names(node):
    """Names a top-level statement binds (functions, classes, assignment targets, imports)."""
    if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
        return {node.name}
    if isinstance(node, (ast.Import, ast.ImportFrom)):
        return {(a.asname or a.name).split(".")[0] for a in node.names}
    if isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
        targets = node.targets if isinstance(node, ast.Assign) else [node.target]
        names = set()
        for target in targets:
            names |= {n.id for n in ast.walk(target) if isinstance(n, ast.Name)}
        return names
    return set()


def global_reads(statement_source):
    """Module-level names a statement reads, when it runs or when what it defines is called.

    Parameters and local variables of functions (and lambdas, comprehensions)
    are not counted: only names that resolve to the module's globals.

    Parameters
    ----------
    statement_source : str
        The source of one top-level statement.

    Returns
    -------
    set of str
    """
    def walk(table):
        names = {s.get_name() for s in table.get_symbols()
                 if s.is_referenced() and (table.get_type() == "module" or s.is_global())}
        for child in table.get_children():
            names |= walk(child)
        return names
    return walk(symtable.symtable(statement_source, "<statement>", "exec"))

"""Every third-party package the project's code and tests import is declared in pyproject.toml."""
import ast
import re
import sys
import tomllib
from importlib.metadata import packages_distributions

from autograder.catalog import REPO_ROOT

FOLDERS = ("autograder", "solutions", "tests", "bench")


def _declared():
    project = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())["project"]
    requirements = project["dependencies"] + [r for extra in project["optional-dependencies"].values() for r in extra]
    return {re.split(r"[<>=!~\[; ]", r, maxsplit=1)[0].lower().replace("_", "-") for r in requirements}


def _imported():
    """Top-level names imported anywhere, with the files importing them."""
    found = {}
    for folder in FOLDERS:
        for path in (REPO_ROOT / folder).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.Import):
                    names = [alias.name for alias in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names = [node.module]
                else:
                    continue
                for name in names:
                    found.setdefault(name.split(".")[0], set()).add(path.relative_to(REPO_ROOT).as_posix())
    return found


def test_every_imported_third_party_package_is_declared():
    local = {p.stem for folder in FOLDERS for p in (REPO_ROOT / folder).rglob("*.py")} | set(FOLDERS)
    distributions = packages_distributions()
    declared = _declared()
    undeclared = {}
    for name, files in _imported().items():
        if name in sys.stdlib_module_names or name in local:
            continue
        owners = {d.lower().replace("_", "-") for d in distributions.get(name, [name])}
        if not owners & declared:
            undeclared[name] = sorted(files)
    assert not undeclared, f"imported but not declared in pyproject.toml: {undeclared}"

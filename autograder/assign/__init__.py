"""Building what is handed out or checked: solved copies, mutants, the example class, the
student release and Gradescope's archive."""
import shutil
from pathlib import Path


def fresh_folder(path):
    """An empty folder at ``path`` (what was there is removed), as a Path."""
    path = Path(path)
    if path.exists():
        shutil.rmtree(path)
    path.mkdir(parents=True)
    return path

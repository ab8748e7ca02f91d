"""Running student code in separate, confined processes.

The grader's side: ``session.py`` (the zygote, its workers' limits and pipes) and
``batches.py`` (the batch loop, results and faults, shared with the self-check).
The worker's side runs as a script, outside the grader's packages, from the files
``session.Zygote`` copies into a folder of their own: ``inside.py`` (zygote,
keeper and worker), ``calls.py`` (loading and running the student's code),
``confine.py``, and the two both sides import, ``messages.py`` (what crosses the
pipes) and ``wire.py`` (the values in it); with ``utils.py`` and ``check.py``
from ``ch02/``, which the notebooks import.
"""

"""Running student code in separate, confined processes.

``inside.py`` and ``wire.py`` are the only files the student's processes see:
they run as a script, outside the grader's packages. ``session.py`` is the
grader's side.
"""

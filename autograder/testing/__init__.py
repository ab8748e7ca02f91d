"""Running declarative tests against a student's notebook: shared by grading and self-checks."""

"""Grading: run the hidden tests of each notebook against a student's definitions."""

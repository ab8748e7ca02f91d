"""Autograder for the Chapter 2 exercises."""

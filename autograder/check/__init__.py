"""The student's self-check: public checks of one notebook, no reference needed."""

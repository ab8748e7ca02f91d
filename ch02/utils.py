"""Helpers given to students: plotting and animation for the Chapter 2 notebooks.

Nothing here is graded; the notebooks import what they need from this module.
"""
import numpy as np
import matplotlib.pyplot as plt

"""Building the versions of the notebooks that are handed out or checked: solved copies."""

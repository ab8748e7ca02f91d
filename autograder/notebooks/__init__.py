"""Reading notebooks and taking code out of them, without running anything."""

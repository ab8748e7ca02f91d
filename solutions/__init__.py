"""Reference solutions of the Chapter 2 exercises, one module per notebook.

Every graded function is defined at module level under the name the contract
gives it, and uses only names that its starter notebook also defines (the same
imports under the same aliases, the same constants), so that its source can be
transplanted into the notebook to build the solved copy.
"""

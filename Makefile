# Every target installs the virtual environment first when it is missing or
# older than pyproject.toml.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
SUBMISSIONS ?= examples/submissions
OUT ?= grades
JOBS ?=
# Single-threaded BLAS: parallel jobs share the cores, and threaded BLAS slows SLSQP tenfold.
export OPENBLAS_NUM_THREADS ?= 1
export OMP_NUM_THREADS ?= 1

.PHONY: install test grade check solved

install: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	@command -v $(PYTHON) >/dev/null || { echo "$(PYTHON) not found: install Python 3.11 or run make PYTHON=python3"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	$(PY) -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $@

test: install
	$(PY) -m ruff check autograder solutions tests bench
	MPLBACKEND=Agg $(PY) -m pytest

# After every edit, under a minute: everything but the marked slow groups, the hidden tests' checks
# replayed on recorded sandbox results (a notebook whose recording the replay finds missing or stale
# is recorded first: minutes, said so). pytest exits 5 when no test ran or every one skipped
# (tests/conftest.py): make fails then too.
.PHONY: test-fast
test-fast: install
	$(PY) -m ruff check autograder solutions tests bench
	MPLBACKEND=Agg $(PY) -m pytest -q -m 'not (sandbox or notebooks or solutions or slow or container)'

# Gradescope played from nothing (root, debootstrap; a few minutes): the zip's setup.sh on a
# fresh Debian, then run_autograder for each submission in a fresh container of that image.
.PHONY: test-gradescope
test-gradescope: install
	MPLBACKEND=Agg $(PY) -m pytest -m container tests/gradescope

grade: install
	$(PY) -m autograder grade $(SUBMISSIONS) --out $(OUT) $(if $(JOBS),--jobs $(JOBS))

check: install
	$(PY) -m autograder check $(NB)

solved: install
	$(PY) -m autograder assign solved build/solved

.PHONY: examples
examples: install
	$(PY) -m autograder assign examples examples/submissions

.PHONY: student
student: install
	$(PY) -m autograder assign student dist/student

.PHONY: gradescope
gradescope: install
	$(PY) -m autograder assign gradescope dist/autograder.zip

.PHONY: bench
bench: install
	$(PY) bench/benchmark.py

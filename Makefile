# ur10fd: every command creates .venv if it is missing and installs the project into it.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
PIP_FLAGS ?= --disable-pip-version-check -q

.PHONY: install train test test-all reproduce bench clean

$(STAMP): pyproject.toml requirements-cpu.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install $(PIP_FLAGS) --upgrade pip
	$(PY) -m pip install $(PIP_FLAGS) -c requirements-cpu.txt -e '.[test,cluster]'
	touch $(STAMP)

install: $(STAMP)

train: $(STAMP)
	$(PY) -m ur10fd.train $(ARGS)

# make test: the fast suite, 2 workers (pytest-xdist), the 15 slowest tests listed at the end;
# make test-all: every test (the slow ones too) and hypothesis's full example counts (CI runs it).
TEST_FLAGS ?= -n 2 --dist loadfile --durations=15

test: $(STAMP)
	$(PY) -m pytest -q $(TEST_FLAGS) $(ARGS)

test-all: $(STAMP)
	HYPOTHESIS_PROFILE=full $(PY) -m pytest -q -m '' $(TEST_FLAGS) $(ARGS)

# Tables V and VI (the early-stopped protocols with 20 seeds a cell, adam and best with 3), regenerated into
# experiments/; about 56 minutes on 2 cores (3350 s, issue 20), reproduce.sh prints its own time at the end
reproduce: $(STAMP)
	PY=$(PY) bash experiments/reproduce.sh

bench: $(STAMP)
	$(PY) -m ur10fd.bench $(ARGS)

clean:
	rm -rf $(VENV) outputs multirun .pytest_cache build *.egg-info
	find . -name __pycache__ -type d -prune -exec rm -rf {} +

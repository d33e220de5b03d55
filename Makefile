# vtg_gym: the two Quickstart commands are `make demo` and `make test`.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
PIP_FLAGS ?= -q

.PHONY: install demo test test-fast pictures clean

$(VENV)/.installed: pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install $(PIP_FLAGS) --upgrade pip
	$(PY) -m pip install $(PIP_FLAGS) -c constraints.txt -e ".[all]"
	touch $@

install: $(VENV)/.installed

demo: install
	$(PY) -m vtg_gym.tools.demo

test: install
	$(PY) -m pytest -q -n 2 --dist loadfile --no-loadscope-reorder --durations=15 tests

test-fast: install
	$(PY) -m pytest -q -m "not slow" tests

pictures: install
	$(PY) -m vtg_gym.tools.pictures --out pictures

clean:
	rm -rf $(VENV) .pytest_cache

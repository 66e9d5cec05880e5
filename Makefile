# chasecam — the two set-up commands of the README are `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	# MAVProxy pulls in opencv-python, which shares the cv2 folder with our contrib
	# headless build (MOSSE/CSRT live in contrib): put ours back on top.
	$(PY) -m pip install --quiet --force-reinstall --no-deps opencv-contrib-python-headless
	touch $(STAMP)

demo: $(STAMP)  ## install, then run a simulated chase of the walk scenario
	$(VENV)/bin/chasecam sim --scenario walk --seed 1

test: $(STAMP)  ## install, then run lint, architecture contracts and the whole test suite
	$(VENV)/bin/ruff check src tests benchmarks
	$(VENV)/bin/ruff format --check src tests benchmarks
	$(VENV)/bin/lint-imports
	$(PY) -m pytest

bench: $(STAMP)  ## performance benchmarks (print numbers; not tests)
	$(VENV)/bin/chasecam bench --perf

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache

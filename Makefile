# Each target sets up its own virtualenv on a fresh machine.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: venv test lint demo bench clean

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# The CPU build of torch lies on disk: install it first so nothing pulls a CUDA build.
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e ".[dev]"
	touch $(STAMP)

venv: $(STAMP)

lint: $(STAMP)
	$(VENV)/bin/ruff check r2wrap tests examples benchmarks
	$(VENV)/bin/ruff format --check r2wrap tests examples benchmarks
	$(VENV)/bin/mypy r2wrap

test: lint
	$(VENV)/bin/python -m pytest r2wrap tests -q

# The main job: SAC with R² and the authors' BC term (STIR²) from the shipped demos, about a minute.
demo: $(STAMP)
	$(VENV)/bin/r2wrap train metaworld/button-press-v3 --method stir2 \
		--demos r2wrap/metaworld-button-press-v3/expert-v0 --steps 4000 --seed 0

bench: $(STAMP)
	$(PY) benchmarks/overhead.py

clean:
	rm -rf $(VENV)

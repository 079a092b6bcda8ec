# Each target sets up its own virtualenv on a fresh machine.
VENV ?= .venv
PY := $(VENV)/bin/python
# Two install sets: the demo's (what `r2wrap train` needs) and dev's (everything, for the tests).
DEMO_STAMP := $(VENV)/.installed-demo
STAMP := $(VENV)/.installed

.PHONY: venv test lint demo bench dist check-install docs clean

# --no-compile: Python writes the .pyc of what it imports on first use, instead of pip compiling every
# file of torch and the rest up front (about 30 s of CPU saved, 3 s paid back on the first import).
PIP := $(PY) -m pip install -q --no-compile

# The CPU build of torch lies on disk: install it first so nothing pulls a CUDA build.
define venv_with_torch
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PIP) torch==2.13.0
endef

$(STAMP): pyproject.toml
	$(venv_with_torch)
	$(PIP) -e ".[dev]"
	touch $(DEMO_STAMP) $(STAMP)

# SB3, Meta-World and Minari; in a clone the datasets come from datasets/minari (no download).
$(DEMO_STAMP): pyproject.toml
	$(venv_with_torch)
	$(PIP) -e ".[sb3,metaworld,minari]"
	touch $(DEMO_STAMP)

venv: $(STAMP)

lint: $(STAMP)
	$(VENV)/bin/ruff check r2wrap tests examples benchmarks studies datasets docs/_scripts
	$(VENV)/bin/ruff format --check r2wrap tests examples benchmarks studies datasets docs/_scripts
	$(VENV)/bin/mypy r2wrap
	$(VENV)/bin/lint-imports

# The linters, the documentation site (warnings are errors) and the suite: what CI runs.
test: lint docs
	$(VENV)/bin/python -m pytest r2wrap tests -q

# The main job: SAC with R² and the authors' BC term (STIR²) from the shipped demos, about a minute.
demo: $(DEMO_STAMP)
	$(VENV)/bin/r2wrap train metaworld/button-press-v3 --method stir2 \
		--demos r2wrap/metaworld-button-press-v3/expert-v0 --steps 4000 --seed 0

bench: $(STAMP)
	$(PY) benchmarks/overhead.py

# r2wrap's sdist and wheel, and the r2wrap-datasets ones built from datasets/, checked as PyPI would.
dist: $(STAMP)
	rm -rf dist
	$(PY) -m build --outdir dist .
	$(PY) -m build --outdir dist datasets
	$(VENV)/bin/twine check --strict dist/*

# Builds the wheels, installs them into a fresh virtualenv and runs a user's first steps outside the clone.
check-install: $(STAMP)
	$(PY) -m pytest tests/test_installed_package.py -m slow -q -p no:cacheprovider

# The Sphinx site (furo, MyST): warnings are errors, every cross-reference must resolve.
docs: $(STAMP)
	$(VENV)/bin/sphinx-build -W --keep-going -n -b html docs docs/_build/html

clean:
	rm -rf $(VENV) dist

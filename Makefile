# The README's two commands are `make run` and `make test`; .ci/run calls `make test`.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip
STAMP  := $(VENV)/.installed

.PHONY: install run report test pytest lint format check-codestyle type bench docs clean

# torch's CPU build. Empty: pip's own indexes (here a local CPU wheel). On a machine without one, the public
# index's torch==2.13.0 for Linux is the CUDA build: make install TORCH_INDEX=https://download.pytorch.org/whl/cpu
# (PyTorch's CPU wheel index, used for the torch line only; see constraints.txt).
TORCH_INDEX ?=

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(PIP) install -c constraints.txt $(if $(TORCH_INDEX),--index-url $(TORCH_INDEX)) torch==2.13.0
	$(PIP) install -c constraints.txt -e ".[rl,dev,zoo,distributed,docs,mpc]"
	$(PY) -m afsmc_gym.cli warmup
	touch $(STAMP)

install: $(STAMP)

## The main job: evaluate the paper's controllers (and the committed agents) and reproduce Tables 2-3, Figures 1-4.
run: $(STAMP)
	$(PY) -m afsmc_gym.cli evaluate --out outputs/evaluation

## Regenerate docs/reproduction.md and docs/figures (about 5 min on 2 cores).
report: $(STAMP)
	$(PY) -m afsmc_gym.cli report --out docs

## The whole test suite, after the linter, the type checker and the strict docs build (what CI runs).
test: $(STAMP) lint type docs
	$(PY) -m pytest -q

pytest: test

lint: $(STAMP)
	$(PY) -m ruff check afsmc_gym baselines tests benchmarks

format: $(STAMP)
	$(PY) -m ruff format afsmc_gym baselines tests benchmarks
	$(PY) -m ruff check --fix afsmc_gym baselines tests benchmarks

check-codestyle: $(STAMP)
	$(PY) -m ruff format --check afsmc_gym baselines tests benchmarks

type: $(STAMP)
	$(PY) -m mypy afsmc_gym

bench: $(STAMP)
	$(PY) benchmarks/bench_env.py
	$(PY) benchmarks/bench_controllers.py
	$(PY) benchmarks/bench_evaluation.py
	$(PY) benchmarks/bench_residual.py
	$(PY) benchmarks/bench_robustness.py --monte-carlo --jobs 2 --no-steps

## The docs site (mkdocs-material + mkdocstrings): a broken link or a missing reference fails the build.
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict --site-dir site

clean:
	rm -rf $(VENV) build site *.egg-info .pytest_cache .mypy_cache .ruff_cache

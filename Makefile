# The project's set-up and checks. `make run` and `make test` are the README's two commands.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp

.PHONY: setup run test lint typecheck docs format bench bench-ray clean

# Idempotent: a second run only re-installs when pyproject.toml changed.
# torch is pinned to the CPU build on disk first, so nothing pulls a CUDA build.
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --disable-pip-version-check --upgrade pip
	$(PY) -m pip install -q --disable-pip-version-check torch==2.13.0
	# pygame and pygame-ce install the same files: drop a pygame an older set-up installed
	# (and pygame-ce with it, whose files that removal would break; it is installed again).
	if $(PY) -m pip show -q pygame >/dev/null 2>&1; then $(PY) -m pip uninstall -q -y pygame pygame-ce; fi
	$(PY) -m pip install -q --disable-pip-version-check -e ".[dev,algos,ray,highway]"
	# Compile numba's kernels once into its on-disk cache (test workers then load them).
	$(PY) scripts/compile_kernels.py
	touch $(STAMP)

setup: $(STAMP)

# The main job: the benchmark's quick preset on the shipped demonstrations (every method
# trained on small budgets and evaluated on the four test sets), written to results/quick/;
# then one fold of the UPO benchmark on the thesis's own data (20 of its 50 test images, the
# authors' FCN against our RRT* and a SeqGAIL planner trained on the fold), to results/quick-upo/.
run: setup
	$(VENV)/bin/crowdnav benchmark --preset quick --out results/quick
	$(VENV)/bin/crowdnav upo-benchmark --sets upo-human --folds 1 --max-test 20 \
		--rows straight label fcn rrtstar seqgail+plan --budget seqgail_timesteps=1000 \
		--out results/quick-upo

# The whole suite, the Ray tests included (one xdist group: one local Ray cluster), inside a
# loopback-only network namespace when unshare -n works (root), else as it is (scripts/loopback).
test: setup lint typecheck docs
	scripts/loopback $(PY) -m pytest -q -n 2 --dist loadgroup --durations=15

lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

typecheck: setup
	$(VENV)/bin/mypy

# The documentation site (mkdocs.yml, docs/), warnings as errors: broken links and anchors, and
# pages left out of the nav, fail. (Not -q: with it mkdocs does not count the warnings.)
docs: setup
	$(VENV)/bin/mkdocs build --strict -d site

format: setup
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

bench: setup
	$(PY) benchmarks/env_throughput.py
	$(PY) benchmarks/mc_rollouts.py

# Local process pool against the Ray backend (Ray only inside the loopback namespace).
bench-ray: setup
	scripts/loopback $(PY) benchmarks/ray_backend.py

clean:
	rm -rf $(VENV) results site .pytest_cache .ruff_cache .mypy_cache

# irljax: `make bench` runs the navigation sweep, `make test` runs the CPU tests.
# Both create .venv from pyproject.toml when it is missing or older than pyproject.toml.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
RESULTS ?= results
BENCH_ARGS ?=
# Test processes (pytest-xdist; each test file runs whole in one of them, so its
# module fixtures are built once): auto = one per core, at most 4. TEST_WORKERS=0: one process.
TEST_WORKERS ?= auto
XDIST = -n $(TEST_WORKERS) --maxprocesses 4 --dist loadfile
# Extra pip requirements, e.g. EXTRA_PIP='jax[cuda12]' for an NVIDIA GPU.
EXTRA_PIP ?=

.PHONY: venv test test-slow lint bench bench-quick bench-mjx speed fig4 parity clean mutate

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev]' $(EXTRA_PIP)
	@touch $(STAMP)

venv: $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest -q $(XDIST)

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow $(XDIST)

lint: $(STAMP)
	$(BIN)/ruff check irljax envs benchmarks tests
	$(BIN)/ruff format --check irljax envs benchmarks tests

# The navigation suite for the four profiles (paper, public-code, corrected, modern):
# Tables I-III, ablation, step-size control, Figs. 5-8. At the paper's scale when JAX sees
# an accelerator (results/navigation), else the quick configuration
# (results/navigation-quick); BENCH_ARGS='--scale paper' forces the paper's scale,
# BENCH_ARGS='--out DIR' another folder.
bench: $(STAMP)
	$(BIN)/python -m irljax bench $(BENCH_ARGS)

# The reduced configuration (minutes on a 2-core CPU) on any machine.
bench-quick: $(STAMP)
	$(BIN)/python -m irljax bench --scale quick $(BENCH_ARGS)

# The public-code profile on the authors' demo changes vs their stored returns.
parity: $(STAMP)
	$(BIN)/python benchmarks/parity.py --out benchmarks/results/parity

speed: $(STAMP)
	$(BIN)/python benchmarks/speed.py --out benchmarks/speed_results.json

fig4: $(STAMP)
	$(BIN)/python -m irljax fig4 --out $(RESULTS)/fig4.png

# Mutation testing (slow: about half an hour on a 2-core CPU). mutmut mutates
# irljax/estimators.py and irljax/store.py and runs, for each mutant, the fast tests that
# cover the mutated function ([tool.mutmut] in pyproject.toml); starts afresh each time,
# then lists the survivors (`mutmut show NAME` prints one's diff). One file only:
# `rm -rf mutants && .venv/bin/mutmut run "irljax.store.*"`. Recorded runs:
# benchmarks/results/mutation/README.md.
mutate: $(STAMP)
	rm -rf mutants
	$(BIN)/mutmut run
	$(BIN)/mutmut results

clean:
	rm -rf $(VENV) .pytest_cache

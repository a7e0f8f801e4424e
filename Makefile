# samara — the commands a newcomer types: `make run`, `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
OUT    ?= out/demo

.PHONY: install run demo test test-fast test-long test-protocol bench bench-lbm bench-gpu lint reliability docs serve worker clean

install: $(STAMP)

# Re-install only when the project's own dependency list changes.
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

# The main job: design a seed that falls slowly (the steady descent over the last 30 % of a
# 0.7 s flight, when the seeds have settled into their terminal fall) from two natural
# seeds (the built-in library's two dipterocarp-like shapes where ../shared/seeds is absent)
# on the default 41³ lattice, embedded (SQLite + inline executor), then re-fly the start,
# each base and the optimised design under RUN_REFLIGHTS fresh α and compare them launch by
# launch: the table and the paired verdicts are printed and land, with the figures, in
# $(RUN_OUT). 18 flights: minutes on 2 cores (docs/results.md, "`make run`"). Started
# again it finds its finished study there; `rm -rf $(RUN_OUT)` starts over.
RUN_OUT ?= out/run
RUN_REFLIGHTS ?= 3
RUN_TASK ?= $(if $(wildcard ../shared/seeds/natural5000/momenta.npz),examples/run.yaml,examples/run-builtin.yaml)
run: install
	$(BIN)/samara study paper descent --task $(RUN_TASK) --reflights $(RUN_REFLIGHTS) --out $(RUN_OUT)

# Blend natural seeds (built-in ones where ../shared is absent): mesh, render, quality report.
demo: install
	$(BIN)/samara demo --out $(OUT)

test: install
	$(BIN)/python -m pytest

test-fast: install
	$(BIN)/python -m pytest -m "not slow and not reliability and not long"

# Minutes-long physics checks (the 1 s autorotation flight on 41³) and the whole `make run`
# with each of its task files (its claim: at least 15 % slower than the best base, the paired
# interval below zero); not in `make test`.
test-long: install
	$(BIN)/python -m pytest -m long --durations=0

# The whole Log* protocol (every species withheld in turn, five random shapes, two remeshed)
# alone: 19 min on 2 cores shared with a study (docs/studies/log-fit.md); also part of
# `make test-long`.
test-protocol: install
	$(BIN)/python -m pytest -m protocol tests/shapes/test_log_protocol.py

bench: install
	$(BIN)/samara bench shoot --json
	$(BIN)/samara bench quality --json

# The coupled flight step (lattice + cut cells + rigid body) on 41³: single and batched.
bench-lbm: install
	$(BIN)/samara bench lbm --json
	$(BIN)/samara bench lbm --batch 4 --json

# On a GPU (Taichi's cuda kernels): cuda against native agreement, then the step at batch 1
# and 64; needs an NVIDIA device.
bench-gpu: install
	$(BIN)/python -m pytest -m gpu tests/sim/test_gpu.py
	$(BIN)/samara bench lbm --arch cuda --kernels taichi --json
	$(BIN)/samara bench lbm --arch cuda --kernels taichi --batch 64 --steps 200 --json

# ruff, the formatter, mypy, and the import contracts of pyproject.toml (the layers of
# docs/architecture.md §2; imports inside functions count).
lint: install
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy shared services worker api cli
	$(BIN)/lint-imports --no-cache

# The docs' generated tables (between <!-- table: KIND JSON --> markers), rebuilt from their JSON.
docs: install
	$(BIN)/samara report docs

reliability: install
	$(BIN)/python -m pytest -m "reliability or reliability_smoke" -s tests/reliability

# The service: API + coordinator + dashboard (http://127.0.0.1:8000/), and a worker of the pool.
serve: install
	$(BIN)/samara serve

worker: install
	$(BIN)/samara worker --queues cpu

clean:
	rm -rf $(VENV) out .pytest_cache .mypy_cache .ruff_cache

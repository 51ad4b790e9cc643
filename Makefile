# irondog: the two entry points are `make main` (the main job) and `make test`.
SHELL := /bin/bash
VENV ?= .venv
PY := $(VENV)/bin/python
export VIRTUAL_ENV := $(abspath $(VENV))
export PATH := $(VIRTUAL_ENV)/bin:$(PATH)

.PHONY: all venv build main rough demo test lint rust-test py-test plots clean

all: test

# A venv with the build, test and lint tools (requirements-dev.txt); re-made when that changes.
# Without pip's cache: torch's CUDA wheel alone is 5.4 GB, and a cached copy would double the
# disk a fresh install needs.
$(VENV)/.installed: requirements-dev.txt
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --no-cache-dir --upgrade pip
	$(PY) -m pip install -q --no-cache-dir -r requirements-dev.txt
	touch $@

venv: $(VENV)/.installed

# Build the Rust extension into the venv (release: the maths is fast either way, the sim is not).
build: venv
	maturin develop --release -q

# The main job: evaluate the baseline trot, train a residual policy with the default budget of
# train/hyperparams/ppo.yml (1.3 M steps, 12-15 min here), evaluate it on the same seeded episodes and print
# both side by side. Results go to $(RUN) (the run) and $(OUT) (JSON and plots).
RUN_STAMP := $(shell date +%Y%m%d-%H%M%S)
RUN ?= runs/main-$(RUN_STAMP)
OUT ?= out/main
main: build
	mkdir -p $(OUT)
	$(PY) train/evaluate.py --policy trot --episodes 128 --json $(OUT)/eval_trot.json --plots $(OUT)/trot
	$(PY) train/train.py --run-dir $(RUN) --json $(OUT)/train.json
	$(PY) train/evaluate.py --policy $(RUN) --compare trot --episodes 128 --json $(OUT)/compare.json --plots $(OUT)/compare

# Issue 13's rough-ground scenario (train/hyperparams/rough.yml): train it (ROUGH_TRAIN_ARGS adds
# train.py flags, e.g. --total-timesteps 20000 for a smoke run), then evaluate it against the
# baseline trot on 128 seeded episodes (seeds 1,000,000 on, away from the training seeds) of the
# scenario at its full ±4 cm with the pushes: the curriculum off, so every episode is at the last
# level; then the same on flat ground without pushes (the tracking check). Results go to
# $(ROUGH_RUN) and $(ROUGH_OUT).
ROUGH_RUN ?= runs/rough-$(RUN_STAMP)
ROUGH_OUT ?= out/rough
ROUGH_TRAIN_ARGS ?=
ROUGH_EPISODES ?= 128
rough: build
	mkdir -p $(ROUGH_OUT)
	$(PY) train/train.py --hyperparams train/hyperparams/rough.yml --run-dir $(ROUGH_RUN) --json $(ROUGH_OUT)/train.json $(ROUGH_TRAIN_ARGS)
	$(PY) train/evaluate.py --policy $(ROUGH_RUN) --compare trot --episodes $(ROUGH_EPISODES) --config-override task.terrain.curriculum=false --json $(ROUGH_OUT)/compare_rough.json --plots $(ROUGH_OUT)/rough
	$(PY) train/evaluate.py --policy $(ROUGH_RUN) --compare trot --episodes $(ROUGH_EPISODES) --terrain flat --config-override task.randomization.push_rate=0 --json $(ROUGH_OUT)/compare_flat.json --plots $(ROUGH_OUT)/flat

# The robot's maths: the mass table, the six-bar diagram and the gait plots.
demo: build
	$(PY) scripts/demo.py --out out

# Re-draw the figures committed in docs/ (the six-bar diagram and the gait plots).
plots: build
	$(PY) scripts/demo.py --out docs
	rm -f docs/iron_dog_mini.urdf

lint: build
	cargo fmt --all --check
	cargo clippy --workspace --all-targets -- -D warnings
	ruff check python scripts tests train
	ruff format --check python scripts tests train
	mypy
	$(PY) -m mypy.stubtest irondog._native --allowlist stubtest-allowlist.txt

rust-test:
	cargo test --workspace

py-test: build
	$(PY) -m pytest

test: lint rust-test py-test

clean:
	rm -rf $(VENV) target out

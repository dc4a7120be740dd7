# uavmec — one-command setup, tests, training, figures.
PY_BOOT ?= python3
VENV    := .venv
PY      := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
PROFILE ?= quick
TORCH_VERSION := 2.13.0

.PHONY: setup setup-benchmarl test test-benchmarl test-slow test-cluster train evaluate bench reproduce-figures figures check-records clean

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PY_BOOT) -m venv $(VENV)
	$(PY) -m pip install -q torch==$(TORCH_VERSION)
	$(PY) -m pip install -q -e ".[dev]"
	@touch $(STAMP)

setup: $(STAMP)

# uavmec as a BenchMARL task (docs/guides/benchmarl.md) in its own venv: a copy of .venv
# (the same torch, torchrl, tensordict; a minute instead of a fresh venv's seven) plus the
# `benchmarl` extra (benchmarl 1.5.1, torchvision 0.28.0 = torch 2.13.0's). Run its tools
# as `$(PY_BM) -m …`: the copied bin/ scripts still name .venv's python.
VENV_BM  := .venv-benchmarl
PY_BM    := $(VENV_BM)/bin/python
STAMP_BM := $(VENV_BM)/.installed

$(STAMP_BM): $(STAMP) pyproject.toml
	rm -rf $(VENV_BM)
	cp -a $(VENV) $(VENV_BM)
	$(PY_BM) -m pip install -q -e ".[dev,benchmarl]"
	@touch $(STAMP_BM)

setup-benchmarl: $(STAMP_BM)

test: $(STAMP)
	WANDB_MODE=disabled $(PY) -m pytest -q

# the whole default suite on the extra's version set (tests/test_benchmarl.py's tests run
# only here; everything else must pass beside BenchMARL too)
test-benchmarl: $(STAMP_BM)
	WANDB_MODE=disabled $(PY_BM) -m pytest -q

test-slow: $(STAMP)
	WANDB_MODE=disabled $(PY) -m pytest -q -m slow

# SLURM sweeps on a one-node cluster on localhost (experiments/cluster/local_slurm.sh):
# installs slurm-wlm and munge if missing (apt-get, root); the tests start and stop it.
test-cluster: $(STAMP)
	bash experiments/cluster/local_slurm.sh install
	WANDB_MODE=disabled $(PY) -m pytest -q -m cluster

train: $(STAMP)
	WANDB_MODE=disabled $(PY) -m uavmec.train algo=frl profile=quick resume=true

evaluate: $(STAMP)
	$(PY) -m uavmec.evaluate policy=greedy eval.episodes=16

# one thread, every mode; then the fast mode and its draws on both threads (the fastest mode)
bench: $(STAMP)
	$(PY) experiments/bench_env.py --out results/bench_env.json
	$(PY) experiments/bench_env.py --modes compile_slot draws ratio --threads 2 --out results/bench_env_threads2.json

# PROFILE=quick (default): figures/ and docs/results.md from results/records/ (committed);
# PROFILE=smoke: a few-minute end-to-end check into outputs/reproduce-smoke/ (conf/reproduce/smoke.yaml)
# fig. 12's BenchMARL runs are trained with $(PY_BM) (the `benchmarl` extra: set up if missing)
reproduce-figures: $(STAMP) $(STAMP_BM)
	WANDB_MODE=disabled $(PY) experiments/reproduce_figures.py profile=$(PROFILE)

# every figure and table again from the records found, without training
figures: $(STAMP)
	WANDB_MODE=disabled $(PY) experiments/reproduce_figures.py profile=$(PROFILE) aggregate_only=true

# re-run the canary set (uavmec/sweeps/canary.py) and compare with the committed records:
# to the digit on a machine class that has a reference, within the stated tolerance elsewhere.
# SLOW=1 adds the quick FRL training of `make train`; RECORD=1 stores this machine's references.
check-records: $(STAMP)
	WANDB_MODE=disabled $(PY) -m uavmec.sweeps.canary slow=$(if $(SLOW),true,false) record=$(if $(RECORD),true,false)

clean:
	rm -rf outputs multirun figures/.cache

# One entry point for people and CI. A fresh machine needs only python3 (3.10+) and make
# (and, for the scenario-browser tests, Debian's chromium: `make test` installs it with apt-get).
#   make repro   set up the virtual environment and run the whole pipeline (dvc repro)
#   make test    set up the virtual environment, lint (make lint) and run the test suite (what .ci/run calls)
#   make lint    ruff check and ruff format --check (rules and exceptions in pyproject.toml [tool.ruff])
#   make bench   print the benchmark figures
#   make bench-seeds  seed-to-seed spread of the headline numbers (after make repro)
#   make bench-curve  learning curve: val ADE and CLS-NR vs training steps (after dvc repro cache)
#   make study   the study: profiles/study.yaml start to finish with 3 training seeds (~2 h on 2 cores,
#                the trainings two at a time),
#                its report written to reports/study/ (benchmarks/study.py; STUDY_DIR holds the data)
#   make curation-study  the curation strategies on the study's world: pluto and cafe trained on each
#                strategy's split and evaluated (~2.2 h on 2 cores; reports/curation-study/)
#   make bench-scale  the paper-scale dry run on synthetic data (profiles/scale.yaml; hours on 2 cores)
#   make train-gpu  train the variants on a CUDA GPU with the current params.yaml and record them
#                in dvc.lock; copy data/train/, reports/train/ and dvc.lock back and `dvc repro`
#                evaluates on CPU (VARIANTS="pluto cafe" for some; ACCELERATOR=cpu tries it here)
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
# dvc stages call `python`: it must be the venv's, whatever the caller's PATH holds
export PATH := $(abspath $(VENV))/bin:$(PATH)

.PHONY: setup browser lint repro test bench bench-seeds bench-curve bench-scale study curation-study train-gpu clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev]'
	touch $(STAMP)

setup: $(STAMP)

repro: setup
	$(VENV)/bin/dvc repro

# The scenario-browser tests drive Debian's headless chromium (selenium is in the dev extra):
# installed here when missing, where apt-get can; elsewhere those tests skip and say why.
browser:
	@if ! command -v chromium >/dev/null 2>&1 || ! command -v chromedriver >/dev/null 2>&1; then \
	  if command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ]; then \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver) \
	      || echo "make: installing chromium failed: the browser tests will skip"; \
	  else echo "make: no apt-get (or not root): chromium not installed, the browser tests will skip"; fi; \
	fi

lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

test: setup browser lint
	$(PY) -m pytest -n 2 --durations=15

bench: setup
	$(PY) benchmarks/run_all.py

# seed-to-seed spread of the headline numbers (after `make repro`; retrains per seed)
bench-seeds: setup
	$(PY) benchmarks/seed_spread.py --seeds 0 1 2 --reuse-workspace

# learning curve (trains pluto and cafe at each budget; see benchmarks/learning_curve.py)
BUDGETS ?= 250 1000 4000 16000
bench-curve: setup
	$(PY) benchmarks/learning_curve.py --budgets $(BUDGETS) --variants pluto cafe

# the study (benchmarks/study.py: resumes after its last finished step; STUDY_ARGS="--redo" starts over)
STUDY_DIR ?= /tmp/cafe-ad-study
study: setup
	$(PY) benchmarks/study.py --workdir $(STUDY_DIR) --seeds 0 1 2 --jobs 2 $(STUDY_ARGS)

# the curation comparison on the study's world and budget (benchmarks/curation_study.py: resumes
# likewise; its report goes to reports/curation-study/). CURATION_ARGS="--yardstick-seed 1
# --yardstick-strategies dedup balanced --yardstick-variants pluto --extra-evals
# pluto_hybrid:nonreactive:random pluto:reactive:random cafe_hybrid:nonreactive:random
# cafe:reactive:random" trains those splits' pluto again with seed 1 (uniform always) and
# evaluates PLUTO and CAFE-AD with post-processing and under CLS-R on Test14-random too, as
# reports/curation-study/ did
CURATION_DIR ?= /tmp/cafe-ad-curation
curation-study: setup
	$(PY) benchmarks/curation_study.py --workdir $(CURATION_DIR) --jobs 2 $(CURATION_ARGS)

# the paper-scale dry run (benchmarks/scale_dry_run.py; SCALE_ARGS shrinks it: docs/scale.md gives the arguments of its run)
SCALE_DIR ?= /tmp/cafe-ad-scale
bench-scale: setup
	$(PY) benchmarks/scale_dry_run.py --workdir $(SCALE_DIR) $(SCALE_ARGS)

# training on a GPU: the upstream (synth .. cache) is built or reused by dvc, each variant trains
# outside dvc with train.accelerator overridden (same params otherwise, same data/train/<variant>/
# layout, a CPU-loadable model.pt), then `dvc commit` records its stage as done, so `dvc repro`
# on a CPU machine goes on with mine / evaluate (evaluate_learned needs all four variants)
VARIANTS ?= pluto apt csfi cafe
ACCELERATOR ?= gpu
train-gpu: setup
	$(VENV)/bin/dvc repro cache
	for v in $(VARIANTS); do $(PY) pipeline/train.py --variant $$v --accelerator $(ACCELERATOR) || exit 1; done
	for v in $(VARIANTS); do $(VENV)/bin/dvc commit -f train@$$v || exit 1; done

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis

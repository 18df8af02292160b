# Every habit of the project has an entry here.  All targets create .venv on first use.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo example test lint docs bench clean robosuite

# the robosuite extra without what robosuite's simulation never imports (see pyproject.toml):
# mink's cap on numpy (< 2) would change the numpy every test runs on.  These are what it
# imports: numba (and its llvmlite), cv2 (headless: no display here) and termcolor.
ROBOSUITE := robosuite==1.5.2 numba==0.68.1 llvmlite==0.50.0 opencv-python-headless==5.1.0.95 \
	termcolor==3.4.0

$(STAMP): pyproject.toml Makefile
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev,docs,bags,hdf5,sim,dask]'
	$(BIN)/pip install --quiet --no-deps $(ROBOSUITE)
	touch $(STAMP)

# pbdlib's real drawings ship with the repository (examples/pbdlib, MIT licence)
PBDLIB := examples/pbdlib/reach_target.npy

demo: $(STAMP)  ## the main job: the paper's evaluation (section V) -> report/report.md
	$(BIN)/imitrec paper -o report --physics --ablation --pbdlib $(PBDLIB)

robosuite: $(STAMP)  ## the robosuite section alone: record, import, run every method -> report-robosuite/
	$(BIN)/imitrec robosuite report -o report-robosuite

example: $(STAMP)  ## the shipped example, explained
	$(BIN)/imitrec reproduce examples/place_cup_on_coaster.json examples/scene.json --explain

test: $(STAMP)  ## the fast suite, on every core (the slow tests: make test-all, CI)
	$(BIN)/pytest -n auto

test-all: $(STAMP)  ## the whole suite, the slow tests too (CI)
	$(BIN)/pytest -n auto -m ''

docs: $(STAMP)  ## the documentation site, built strictly (broken links and references fail) -> site/
	$(BIN)/mkdocs build --strict --clean

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks examples
	$(BIN)/ruff format --check src tests benchmarks examples

bench: $(STAMP)
	$(BIN)/pytest benchmarks --benchmark-only -p no:cacheprovider -s --benchmark-columns=min,median,max,rounds
	$(BIN)/python benchmarks/scaling.py -o docs/performance-scaling.png

clean:
	rm -rf $(VENV) build site *.egg-info

# Each target sets itself up: the first run creates .venv and installs the package.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-all paper data lint clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,plot,dev,ros1]'
	touch $(STAMP)

# The main job: identify A, B, C and f from a shipped log (noisy sensors, as a robot records them).
demo: $(STAMP)
	mkdir -p out
	$(BIN)/mecanum-jax identify data/multisine_paper_noisy.mcap --no-progress --json out/fit.json --plot out/fit.png

paper: $(STAMP)
	$(BIN)/mecanum-jax paper --out out/paper_check.png

data: $(STAMP)
	$(BIN)/python data/generate.py

test: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow" -n auto --dist loadgroup

test-all: $(STAMP)
	$(BIN)/python -m pytest -q -n auto --dist loadgroup

lint: $(STAMP)
	$(BIN)/ruff check .

clean:
	rm -rf $(VENV) out

# Each target sets itself up: the first run creates .venv and installs the package.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-all paper data lint clean docs docs-serve docs-figures docs-outputs docs-recorded

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,plot,dev,ros1,docs,sim]'
	touch $(STAMP)

# The main job: identify A, B, C and f from a shipped log (noisy sensors, as a robot records them).
demo: $(STAMP)
	mkdir -p out
	$(BIN)/mecanum-jax identify data/multisine_paper_noisy.mcap --no-progress --json out/fit.json --plot out/fit.png --overwrite

paper: $(STAMP)
	$(BIN)/mecanum-jax paper --out out/paper_check.png --overwrite

data: $(STAMP)
	$(BIN)/python data/generate.py

# PYTHONDONTWRITEBYTECODE emptied: the test processes (both xdist workers, the processes tests
# start) then reuse the compiled and assertion-rewritten modules instead of each compiling them
# again (2-3 s of every worker's start on this project's machine, which sets it).
TEST_ENV := PYTHONDONTWRITEBYTECODE=

test: $(STAMP)
	$(TEST_ENV) $(BIN)/python -m pytest -q -m "not slow" -n auto --dist loadgroup

test-all: $(STAMP)
	$(TEST_ENV) $(BIN)/python -m pytest -q -n auto --dist loadgroup

lint: $(STAMP)
	$(BIN)/ruff check .

# The documentation site, built into site/. --strict: a broken link, an unresolved reference or
# a docstring that does not render is an error. Open site/index.html to read it from disk (all but
# search, which needs a web server: Material's search runs in a web worker, which browsers do not
# start from file://), or run `make docs-serve` and open http://127.0.0.1:8000/.
FIGURES := docs/figures/translate_and_turn.png docs/figures/paper_check.png docs/figures/fit.png \
	docs/figures/study_histograms.png docs/figures/study_paths.png docs/figures/mujoco_round_trip.png \
	docs/figures/robot.svg docs/figures/pipeline.svg
# Printed output shown on the pages, recorded from real runs on the shipped data.
OUTPUTS := docs/recorded/demo.txt docs/recorded/validate.txt docs/recorded/validate_python.txt
docs: $(STAMP) | $(FIGURES) $(OUTPUTS)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

# The built site over http (search works), at http://127.0.0.1:8000/ until Ctrl-C.
docs-serve: docs
	$(BIN)/python -m http.server 8000 --bind 127.0.0.1 --directory site

# The figures of the docs, made from the shipped data (seeded); `make docs` makes missing ones,
# `make docs-figures` remakes them all.
docs-figures: $(STAMP)
	rm -f $(FIGURES)
	$(MAKE) $(FIGURES)

# `make docs` makes missing ones, `make docs-outputs` records them all again.
docs-outputs: $(STAMP)
	rm -f $(OUTPUTS)
	$(MAKE) $(OUTPUTS)

# The commands of docs/validate.md's first block, run as they stand there, in a scratch folder.
docs/recorded/validate.txt:
	rm -rf out/docs-validate && mkdir -p out/docs-validate
	sed -n '/^cat > robot.toml/,/^mecanum-jax identify/p' docs/validate.md > out/docs-validate/run.sh
	cd out/docs-validate && PATH="$(abspath $(BIN)):$$PATH" bash -eu run.sh > out.txt 2>&1
	{ echo "# recorded $$(date -u '+%Y-%m-%d') by make docs-outputs: the validation part of what the commands above printed"; \
	  sed -n '/^validation on/,$$p' out/docs-validate/out.txt; } > $@

# The Python block of docs/validate.md's "From Python", run as it stands there.
docs/recorded/validate_python.txt:
	mkdir -p out
	sed -n '/^## From Python/,/^```$$/p' docs/validate.md | sed '1,/^```python/d;$$d' > out/validate_python.py
	$(BIN)/python out/validate_python.py > out/validate_python.txt 2>&1
	{ echo "# recorded $$(date -u '+%Y-%m-%d') by make docs-outputs"; cat out/validate_python.txt; } > $@

docs/figures/robot.svg docs/figures/pipeline.svg &:
	$(BIN)/python docs/tools/drawings.py docs/figures

docs/figures/translate_and_turn.png:
	$(BIN)/python examples/compare_models.py $@

docs/figures/paper_check.png:
	$(BIN)/mecanum-jax paper --out $@

docs/figures/fit.png:
	$(BIN)/mecanum-jax identify data/multisine_paper_noisy.mcap --no-progress --plot $@

docs/figures/mujoco_round_trip.png:
	$(BIN)/python benchmarks/mujoco_round_trip.py $@

docs/figures/study_histograms.png docs/figures/study_paths.png &:
	rm -rf out/docs-study && mkdir -p out
	$(BIN)/mecanum-jax montecarlo --robots 1000 --duration 10 --path eight --turn 0.5 --plant-model rolling \
	    --controller-model paper --seed 0 --no-progress --out out/docs-study > docs/figures/study_summary.txt
	cp out/docs-study/histograms.png docs/figures/study_histograms.png
	cp out/docs-study/paths.png docs/figures/study_paths.png

# The tutorial (docs/tutorial.md): examples/tutorial.py run for real, each step's output and
# figures written to docs/recorded/tutorial/, and what `make demo` prints to docs/recorded/demo.txt
# (docs/index.md), all committed; `make docs` makes them when missing, `make docs-tutorial`
# remakes them (a few minutes).
.PHONY: docs-tutorial
TUTORIAL := docs/recorded/tutorial/10-reveal.txt
docs: | $(TUTORIAL) docs/recorded/demo.txt

docs-tutorial: $(STAMP)
	rm -f docs/recorded/demo.txt
	$(MAKE) docs/recorded/demo.txt
	$(BIN)/python examples/tutorial.py

$(TUTORIAL):
	$(BIN)/python examples/tutorial.py

docs/recorded/demo.txt:
	mkdir -p out
	$(BIN)/mecanum-jax identify data/multisine_paper_noisy.mcap --no-progress --json out/fit.json --plot out/fit.png --overwrite > $@.tmp
	{ echo "# recorded $$(date -u '+%Y-%m-%d') by make docs-outputs"; cat $@.tmp; } > $@ && rm $@.tmp

# Recorded output of the real robot's logs (not redistributable, so not in the repository):
# made where ../shared/real-logs exists, committed, and shown on docs/calibrate.md as recorded.
REAL_LOGS ?= $(or $(MECANUM_REAL_LOGS),../shared/real-logs)
docs-recorded: $(STAMP)
	test -d $(REAL_LOGS)/polimi-2022 || { echo "no $(REAL_LOGS)/polimi-2022: nothing to record"; exit 1; }
	mkdir -p out
	$(BIN)/mecanum-jax calibrate $(REAL_LOGS)/polimi-2022/bag2.mcap --validate $(REAL_LOGS)/polimi-2022/bag1.mcap \
	    --position-unit ticks --counts-per-rev 42 --gear-ratio 5 --velocity-unit rad/min \
	    --nominal k=0.07,s=0.369 --plot docs/recorded/calibrate.png --overwrite > out/calibrate.txt
	{ echo "# recorded $$(date -u '+%Y-%m-%d %H:%M UTC') by make docs-recorded"; \
	  sed 's|$(REAL_LOGS)|../shared/real-logs|g' out/calibrate.txt; } > docs/recorded/calibrate.txt

clean:
	rm -rf $(VENV) out site

# The two commands of the README: `make demo` and `make test`. Both create the environment first.
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= out
DEMO_MINUTES ?= 2
export ANNY_CACHE_DIR ?= $(CURDIR)/.cache/anny

.PHONY: env demo test clean

# The ray extra is part of the environment so that the test suite runs the Ray executor for real.
# Anny's cache (~790 MB, about 4.5 min on one core here: datagen/anny_model.py) needs only
# torch, anny and numpy: they are installed first, at pyproject's pins, and the cache is built on
# one core while pip installs the rest on the other.
EARLY_PINS = import re, tomllib; deps = tomllib.load(open("pyproject.toml", "rb"))["project"]["dependencies"]; print(" ".join(d for d in deps if re.split("[=<>!~ ]", d)[0] in ("torch", "anny", "numpy")))
$(BIN)/.installed: pyproject.toml
	$(PYTHON) -c 'import sys; assert sys.version_info[:2] == (3, 11), "Python 3.11 is required (bpy 5.0.1)"'
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet $$($(PYTHON) -c '$(EARLY_PINS)')
	$(BIN)/python -m datagen.anny_model & cache=$$!; \
	$(BIN)/python -m pip install --quiet -e '.[dev,ray]'; installed=$$?; \
	wait $$cache && test $$installed -eq 0
	touch $@

env: $(BIN)/.installed

# Render manifests/demo.yaml, validate it, preview it, train a tiny model on it for a few minutes.
demo: env
	$(BIN)/hamgen generate manifests/demo.yaml --out $(OUT)/demo --workers 2
	$(BIN)/hamgen validate $(OUT)/demo
	$(BIN)/hamgen preview $(OUT)/demo --out $(OUT)/demo-preview.png
	$(BIN)/hamgen stats $(OUT)/demo --plot $(OUT)/demo-stats.png
	$(BIN)/hamtrain fit --config training/configs/demo.yaml --data $(OUT)/demo --out $(OUT)/train --minutes $(DEMO_MINUTES) --steps 100000
	@echo "demo done: dataset $(OUT)/demo, preview $(OUT)/demo-preview.png, stats $(OUT)/demo-stats.png, model $(OUT)/train (previews in $(OUT)/train/previews)"

# Two pytest workers (CI has 2 cores). The Anny cache is built first, once, so that the workers
# never race to write it; the slowest tests are listed so that suite time stays visible.
test: env
	$(BIN)/python -c 'from datagen.humans import body_model; body_model()'
	$(BIN)/python -m pytest -q -n 2 --durations=25

clean:
	rm -rf $(OUT)

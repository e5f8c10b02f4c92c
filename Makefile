# Every target creates .venv and installs the project with its pinned dependencies when needed.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
EXTRAS := $(VENV)/.installed-extras

.PHONY: demo test test-slow soak lint format venv clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

# the optional extras (Stable-Baselines3, Ray Tune) so their tests run too
$(EXTRAS): $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[dev,baselines,distributed]'
	touch $(EXTRAS)

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/steadystep reproduce --out report

test: $(EXTRAS)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python -m pytest

test-slow: $(EXTRAS)
	$(BIN)/python -m pytest -m slow; rc=$$?; [ $$rc -eq 0 ] || [ $$rc -eq 5 ]

# the 2000-episode memory soak (about 10 minutes; STEADYSTEP_SOAK_EPISODES=N for another count)
soak: $(STAMP)
	$(BIN)/python -m pytest -m soak -s

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: $(STAMP)
	$(BIN)/ruff check --fix .
	$(BIN)/ruff format .

clean:
	rm -rf $(VENV) build *.egg-info

# formation-smc: two commands on a fresh machine (Python 3.11, pip, gcc):
#   make demo   creates .venv, installs, runs `formation reproduce`
#   make test   creates .venv, installs, runs lint + the whole test suite
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
OUT    ?= results

.PHONY: demo test lint bench generate check clean help

help:
	@echo "make demo     - install into .venv and run 'formation reproduce' (results in $(OUT)/)"
	@echo "make test     - install into .venv, lint, and run the whole test suite"
	@echo "make bench    - run the benchmarks and print their numbers (see docs/benchmarks.md)"
	@echo "make generate - regenerate generated/ from derive/models/*.toml"

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	@touch $(STAMP)

demo: $(STAMP)
	$(BIN)/formation reproduce --out $(OUT)

lint: $(STAMP)
	$(BIN)/ruff check .

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python tests/benchmarks/run.py

generate: $(STAMP)
	@for m in derive/models/*.toml; do $(BIN)/formation generate --model $$m || exit 1; done

check: $(STAMP)
	$(BIN)/formation check --model paper

clean:
	rm -rf $(VENV) *.egg-info .pytest_cache .ruff_cache $(OUT)

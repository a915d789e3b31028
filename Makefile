# formation-smc: two commands on a fresh machine (Python 3.11, pip, gcc):
#   make demo   creates .venv, installs, runs `formation reproduce`
#   make test   creates .venv, installs, runs lint, format check, mypy + the test suite
#               (every test not marked slow; the slow ones, long variants, run in make bench)
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
OUT    ?= results

.PHONY: demo test test-fast lint static format bench generate check clean help toolchains docs-check docs-check-fast

# Cross toolchains and checkers for the embedded-C tests (tool:Debian package), installed
# with apt-get when missing and possible (root); otherwise those tests are skipped.
TOOLCHAIN_PKGS = arm-none-eabi-gcc:gcc-arm-none-eabi arm-none-eabi-gcc:libnewlib-arm-none-eabi \
  arm-linux-gnueabihf-gcc:gcc-arm-linux-gnueabihf arm-linux-gnueabihf-gcc:libc6-dev-armhf-cross \
  qemu-arm:qemu-user valgrind:valgrind cmake:cmake \
  qemu-system-arm:qemu-system-arm cppcheck:cppcheck clang-tidy:clang-tidy \
  chromium:chromium

help:
	@echo "make demo     - install into .venv and run 'formation reproduce' (results in $(OUT)/)"
	@echo "make test     - install into .venv, lint, check formatting and types (mypy), run the tests not marked slow"
	@echo "make test-fast - the same tests without lint, mypy and the toolchain check, stopping at the first failure"
	@echo "make format   - format the tree with ruff format"
	@echo "make bench    - the slow tests (long variants, the full model matrix), then the benchmarks and their numbers (docs/benchmarks.md)"
	@echo "make docs-check - re-run the commands behind the numbers of docs/ and README.md (docs-check-fast: not the slow ones)"
	@echo "make generate - regenerate generated/ from derive/models/*.toml"
	@echo "make toolchains - install the ARM cross toolchains, qemu-user, qemu-system-arm, valgrind, cppcheck, clang-tidy, chromium (apt-get)"

# pip's progress on a terminal: its status lines (Collecting, Installing, ...) one at a time,
# each replacing the last; anything else it prints (a warning, an error) in full.
SHELL := /bin/bash
PIP_STATUS = ^ *(━|Collecting|Using cached|Downloading|Installing|Getting|Preparing|Building|Created|Stored|Attempting|Found|Uninstalling|Successfully|Obtaining|Requirement already|Looking in|Processing|Checking)
# $(call pip_install,ARGS): pip install ARGS through that filter (its exit status kept)
pip_install = set -o pipefail; if [ -t 1 ]; then tty=1; else tty=; fi; \
  $(BIN)/python -m pip install $(1) 2>&1 | awk -v tty=$$tty '/$(PIP_STATUS)/ { if (tty) { printf "\r\033[K  pip: %.90s", $$0; fflush() } next } { if (tty) printf "\r\033[K"; print; fflush() } END { if (tty) printf "\r\033[K" }'

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || { echo "creating $(VENV) with $(PYTHON)"; $(PYTHON) -m venv $(VENV); }
	@echo "installing formation-smc and its pinned dependencies into $(VENV) (a minute or more)"
	@$(call pip_install,--upgrade pip)
	@$(call pip_install,-e '.[test]')
	@echo "installed: $$($(BIN)/formation --version)"
	@touch $(STAMP)

demo: $(STAMP)
	$(BIN)/formation reproduce --out $(OUT)

lint: $(STAMP)
	$(BIN)/ruff check .

# The toolchains' installation (apt-get: about 300 MB of packages, mostly unpacking) runs
# beside the venv's installation and the static checks, which do not need them; the tests
# start when both are done.
test:
	@$(MAKE) --no-print-directory -j2 toolchains static
	$(BIN)/python -m pytest -n auto -m "not slow" --durations=25

static: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

test-fast: $(STAMP)
	$(BIN)/python -m pytest -n auto -m "not slow" -x

format: $(STAMP)
	$(BIN)/ruff format .

# dpkg without an fsync per file, and without the packages' documentation and man pages
APT_FAST = -o Dpkg::Use-Pty=0 -o Dpkg::Options::=--force-unsafe-io \
  -o 'Dpkg::Options::=--path-exclude=/usr/share/doc/*' -o 'Dpkg::Options::=--path-exclude=/usr/share/man/*'

toolchains:
	@missing=""; for pair in $(TOOLCHAIN_PKGS); do tool=$${pair%%:*}; pkg=$${pair#*:}; \
	  command -v $$tool >/dev/null 2>&1 || missing="$$missing $$pkg"; done; \
	if [ -z "$$missing" ]; then echo "toolchains: all present"; exit 0; fi; \
	echo "toolchains: installing$$missing"; \
	if command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ]; then \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
	    $(APT_FAST) $$missing) \
	  || echo "toolchains: apt-get failed; the cross-toolchain tests will be skipped"; \
	else echo "toolchains: need root and apt-get; the cross-toolchain tests will be skipped"; fi

bench: $(STAMP) toolchains
	FORMATION_MATRIX=full $(BIN)/python -m pytest -n auto -m slow
	$(BIN)/python tests/benchmarks/run.py

docs-check: $(STAMP)
	$(BIN)/python tests/docs_check.py --slow

docs-check-fast: $(STAMP)
	$(BIN)/python tests/docs_check.py

generate: $(STAMP)
	@for m in derive/models/*.toml; do $(BIN)/formation generate --model $$m || exit 1; done

check: $(STAMP)
	$(BIN)/formation check --model paper

clean:
	rm -rf $(VENV) *.egg-info .pytest_cache .ruff_cache .mypy_cache $(OUT)

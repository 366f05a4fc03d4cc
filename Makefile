# irb140_fast: every target sets itself up (venv, install, compile) from a bare machine.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
SOURCES := $(shell find src codegen generated -type f \( -name '*.py' -o -name '*.c' -o -name '*.h' -o -name '*.in' -o -name '*.urdf' -o -name '*.toml' -o -name '*.json' \) 2>/dev/null) pyproject.toml setup.py
OUT     ?= paper-study

.PHONY: demo test generate check-generated lint bench sanitize clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

$(STAMP): $(BIN)/python $(SOURCES)
	$(BIN)/pip install -q ".[test]"
	touch $(STAMP)

## demo: the paper's study on the default IRB 140, figures and summary in $(OUT)/
demo: $(STAMP)
	$(BIN)/irb140-fast paper --out $(OUT)

## test: lint, generated-code freshness, the test suite, the quick benchmark
test: $(STAMP)
	$(BIN)/ruff check src codegen tests benchmarks
	$(MAKE) --no-print-directory check-generated
	$(BIN)/python -m pytest
	if $(BIN)/python -c "import irb140_fast.bench" 2>/dev/null; then $(BIN)/irb140-bench --quick --json $(VENV)/bench-quick.json; fi

## generate: rewrite generated/ from the packaged descriptions
generate: $(STAMP)
	$(BIN)/python -m irb140_fast.codegen --default --out generated/irb140

## check-generated: regenerate into a temporary directory and fail on any difference
check-generated: $(STAMP)
	rm -rf $(VENV)/regen && $(BIN)/python -m irb140_fast.codegen --default --out $(VENV)/regen/irb140
	diff -ru generated/irb140 $(VENV)/regen/irb140

lint: $(STAMP)
	$(BIN)/ruff check src codegen tests benchmarks

## sanitize: the generated C under AddressSanitizer + UBSan, then valgrind memcheck
SAN_DIR := $(VENV)/sanitize
SAN_SRC := $(wildcard generated/irb140/*.c src/irb140_fast/csrc/*.c) tests/c/kernel_driver.c
SAN_INC := -Igenerated/irb140 -Isrc/irb140_fast/csrc
sanitize:
	mkdir -p $(SAN_DIR)
	gcc -std=c99 -g -O1 -fno-omit-frame-pointer -fsanitize=address,undefined \
	    -fno-sanitize-recover=all -Wall -Wextra -Werror $(SAN_INC) $(SAN_SRC) -lm -o $(SAN_DIR)/driver-asan
	$(SAN_DIR)/driver-asan
	gcc -std=c99 -g -O2 -Wall -Wextra -Werror $(SAN_INC) $(SAN_SRC) -lm -o $(SAN_DIR)/driver
	valgrind -q --error-exitcode=1 --leak-check=full $(SAN_DIR)/driver

bench: $(STAMP)
	$(BIN)/irb140-bench

clean:
	rm -rf $(VENV) build *.egg-info src/*.egg-info

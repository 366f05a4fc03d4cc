# irb140_fast: every target sets itself up (venv, install, compile) from a bare machine.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
SOURCES := $(shell find src codegen generated -type f \( -name '*.py' -o -name '*.c' -o -name '*.h' -o -name '*.in' -o -name '*.urdf' -o -name '*.toml' -o -name '*.json' \) 2>/dev/null) pyproject.toml setup.py \
           $(wildcard benchmarks/*.py benchmarks/harness/*)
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
test: lint
	$(MAKE) --no-print-directory check-generated
	$(BIN)/python -m pytest
	$(BIN)/irb140-bench --quick --no-progress --json $(VENV)/bench-quick.json

## generate: rewrite generated/ from the packaged descriptions
generate: $(STAMP)
	$(BIN)/python -m irb140_fast.codegen --default --out generated/irb140

## check-generated: regenerate into a temporary directory and fail on any difference
check-generated: $(STAMP)
	rm -rf $(VENV)/regen && $(BIN)/python -m irb140_fast.codegen --default --out $(VENV)/regen/irb140
	diff -ru generated/irb140 $(VENV)/regen/irb140

lint: $(STAMP)
	$(BIN)/ruff check src codegen tests benchmarks

## sanitize: every C file (generated and csrc) with -Werror, driven under ASan + UBSan, then
## valgrind memcheck: tests/c/*_driver.c (kernels, IK, numerical IK, simulator) with exact-size buffers
SAN_DIR     := $(VENV)/sanitize
SAN_LIB     := $(wildcard generated/irb140/*.c src/irb140_fast/csrc/*.c) tests/c/check.c
SAN_DRIVERS := kernel_driver ik_driver ikn_driver sim_driver
SAN_CFLAGS  := -std=c99 -g -Wall -Wextra -Werror -pedantic -Igenerated/irb140 \
               -Isrc/irb140_fast/csrc -Itests/c
SAN_ASAN    := -O1 -fno-omit-frame-pointer -fsanitize=address,undefined,float-cast-overflow \
               -fno-sanitize-recover=all
sanitize:
	rm -rf $(SAN_DIR) && mkdir -p $(SAN_DIR)/asan $(SAN_DIR)/plain
	for src in $(SAN_LIB); do \
	    obj=$$(basename $$src .c).o; \
	    gcc $(SAN_CFLAGS) $(SAN_ASAN) -c $$src -o $(SAN_DIR)/asan/$$obj || exit 1; \
	    gcc $(SAN_CFLAGS) -O2 -c $$src -o $(SAN_DIR)/plain/$$obj || exit 1; \
	done
	for d in $(SAN_DRIVERS); do \
	    gcc $(SAN_CFLAGS) $(SAN_ASAN) tests/c/$$d.c $(SAN_DIR)/asan/*.o -lm \
	        -o $(SAN_DIR)/asan/$$d || exit 1; \
	    ASAN_OPTIONS=detect_leaks=1 $(SAN_DIR)/asan/$$d || exit 1; \
	done
	for d in $(SAN_DRIVERS); do \
	    gcc $(SAN_CFLAGS) -O2 tests/c/$$d.c $(SAN_DIR)/plain/*.o -lm -o $(SAN_DIR)/plain/$$d \
	        || exit 1; \
	    valgrind -q --error-exitcode=1 --leak-check=full $(SAN_DIR)/plain/$$d || exit 1; \
	done

## bench: the full benchmark (a few minutes); table on stdout, JSON in benchmarks/results/
bench: $(STAMP)
	$(BIN)/irb140-bench

clean:
	rm -rf $(VENV) build *.egg-info src/*.egg-info

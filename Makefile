# irb140_fast: every target sets itself up (venv, install, compile) from a bare machine.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
SOURCES := $(shell find src codegen generated -type f \( -name '*.py' -o -name '*.c' -o -name '*.h' -o -name '*.in' -o -name '*.urdf' -o -name '*.toml' -o -name '*.json' \) 2>/dev/null) pyproject.toml setup.py \
           $(wildcard benchmarks/*.py benchmarks/harness/*)
OUT     ?= paper-study

.PHONY: demo test generate check-generated lint bench sanitize sanitize-fastcall clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

$(STAMP): $(BIN)/python $(SOURCES)
	rm -rf build  # setuptools copies build/lib into the wheel: no stale (deleted) sources
	$(BIN)/pip install -q ".[test]"
	touch $(STAMP)

## demo: the paper's study on the default IRB 140, figures and summary in $(OUT)/
demo: $(STAMP)
	$(BIN)/irb140-fast paper --out $(OUT)

## test: lint, generated-code freshness, the test suite (on every core: pytest-xdist, one
## test file per worker at a time so module fixtures are built once; TEST_WORKERS=0 runs it
## in this process), the quick benchmark
TEST_WORKERS ?= auto
test: lint
	$(MAKE) --no-print-directory check-generated
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile --durations=30
	$(BIN)/irb140-bench --quick --no-progress --json $(VENV)/bench-quick.json

## generate: rewrite generated/ from the packaged descriptions
generate: $(STAMP)
	$(BIN)/python -m irb140_fast.codegen --default --out generated/irb140

## check-generated: regenerate into a temporary directory and fail on any difference
check-generated: $(STAMP)
	rm -rf $(VENV)/regen && $(BIN)/python -m irb140_fast.codegen --default --out $(VENV)/regen/irb140
	diff -ru generated/irb140 $(VENV)/regen/irb140

## lint: ruff, then mypy over the package as installed (src/irb140_fast + codegen/ +
## benchmarks/ linked into $(TYPECHECK)); reported paths are mapped back to the checkout
TYPECHECK := $(VENV)/typecheck
lint: $(STAMP)
	$(BIN)/ruff check src codegen tests benchmarks
	rm -rf $(TYPECHECK) && mkdir -p $(TYPECHECK)/irb140_fast
	ln -s $(CURDIR)/src/irb140_fast/* $(CURDIR)/codegen $(CURDIR)/benchmarks $(TYPECHECK)/irb140_fast/
	$(BIN)/mypy --cache-dir $(VENV)/mypy-cache > $(TYPECHECK)/report.txt; rc=$$?; \
	    sed -e 's|^$(TYPECHECK)/irb140_fast/codegen/|codegen/|' \
	        -e 's|^$(TYPECHECK)/irb140_fast/benchmarks/|benchmarks/|' \
	        -e 's|^$(TYPECHECK)/irb140_fast/|src/irb140_fast/|' $(TYPECHECK)/report.txt; \
	    exit $$rc

## sanitize: every C file (generated and csrc) with -Werror, driven under ASan + UBSan, then
## valgrind memcheck: tests/c/*_driver.c (kernels, IK, numerical IK, simulator) with exact-size
## buffers; then the direct-call extension (sanitize-fastcall)
SAN_DIR     := $(VENV)/sanitize
SAN_LIB     := $(wildcard generated/irb140/*.c src/irb140_fast/csrc/*.c) tests/c/check.c
SAN_DRIVERS := kernel_driver ik_driver ikn_driver sim_driver
SAN_CFLAGS  := -std=c99 -g -Wall -Wextra -Werror -pedantic -DIRBF_NO_CLONES -Igenerated/irb140 \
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
	$(MAKE) --no-print-directory sanitize-fastcall

## sanitize-fastcall: the CPython extension (csrc/py-ext/fastcall.c) with -Werror; then it and
## the IRB 140 cffi extension (kernels and simulator) built with ASan + UBSan into a copy of
## the installed package that pytest imports first, and the direct-call tests plus the input
## contract run in a Python with the ASan runtime preloaded (leak checking off: CPython keeps
## objects alive at exit by design). Overruns by the kernels into the arrays fastcall.c
## allocates are caught too, since both sides are instrumented.
FASTCALL_C  := src/irb140_fast/csrc/py-ext/fastcall.c
SAN_PY      := $(abspath $(SAN_DIR))/fastcall
SAN_PYTESTS := tests/inputs/test_fastcall.py tests/inputs/test_api_inputs.py tests/inputs/test_reliability_inputs.py \
               tests/simulation/test_sim_stepper.py
PYCONF       = $(BIN)/python -c "import sysconfig, numpy; print(sysconfig.get_paths()['include'], \
               numpy.get_include(), sysconfig.get_config_var('EXT_SUFFIX'))"
sanitize-fastcall: $(STAMP)
	rm -rf $(SAN_PY) && mkdir -p $(SAN_PY)
	set -e; conf=$$($(PYCONF)); set -- $$conf; inc="-I$$1 -I$$2"; \
	pkg=$$($(BIN)/python -c "import irb140_fast, os; print(os.path.dirname(irb140_fast.__file__))"); \
	gcc -Wall -Wextra -Werror -O2 -fPIC $$inc -c $(FASTCALL_C) -o $(SAN_PY)/fastcall.o; \
	cp -r $$pkg $(SAN_PY)/irb140_fast; \
	gcc -Wall -Wextra -Werror -g -fPIC -shared $(SAN_ASAN) $$inc $(FASTCALL_C) \
	    -o $(SAN_PY)/irb140_fast/_fastcall$$3; \
	rm -f $(SAN_PY)/irb140_fast/_irb140*.so; \
	CFLAGS="$(SAN_ASAN) -g" LDFLAGS="-fsanitize=address,undefined" $(BIN)/python -c \
	    "import sys; sys.path.insert(0, 'src/irb140_fast'); from _cffi_build import make_builder; \
	    make_builder('irb140_fast._irb140', 'generated/irb140').compile(tmpdir='$(SAN_PY)')" \
	    > $(SAN_PY)/cffi-build.log
	PYTHONPATH=$(SAN_PY) LD_PRELOAD=$$(gcc -print-file-name=libasan.so) PYTHONMALLOC=malloc \
	    ASAN_OPTIONS=detect_leaks=0 UBSAN_OPTIONS=print_stacktrace=1 \
	    $(BIN)/python -c "import irb140_fast._fastcall as f, irb140_fast._irb140 as k; \
	    assert all(m.__file__.startswith('$(SAN_PY)/') for m in (f, k)), (f, k); \
	    print('sanitized:', f.__file__, k.__file__)"
	PYTHONPATH=$(SAN_PY) LD_PRELOAD=$$(gcc -print-file-name=libasan.so) PYTHONMALLOC=malloc \
	    ASAN_OPTIONS=detect_leaks=0 UBSAN_OPTIONS=print_stacktrace=1 \
	    $(BIN)/python -m pytest -q -p no:cacheprovider $(SAN_PYTESTS)

## bench: the full benchmark (a few minutes); table on stdout, JSON in benchmarks/results/
bench: $(STAMP)
	$(BIN)/irb140-bench

clean:
	rm -rf $(VENV) build *.egg-info src/*.egg-info

# gen-rp: the two commands of README.md are `make run` and `make test`.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
CC      ?= gcc
CSTRICT := -std=c99 -O2 -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wdouble-promotion -Werror
LINKS   ?= 3

.PHONY: run test test-fast ctest bench bench-quick bench-big bench-deps goldens deps embedded-deps embedded clean

# Debian packages the project needs: a C/C++ compiler (its ASan/UBSan runtimes come with
# it), cppcheck for tests/test_static.py, and Python's venv.
deps:
	@command -v gcc >/dev/null && command -v g++ >/dev/null && command -v cppcheck >/dev/null \
	  && $(PY) -c 'import venv, ensurepip' 2>/dev/null \
	  || { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq gcc g++ make cppcheck python3-venv; }

# The cross toolchain and QEMU for `make embedded` and tests/test_embedded.py.  If they
# cannot be installed the test skips, except under CI (CI=true), where it fails.
EMBEDDED_PKGS := gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm
embedded-deps:
	@{ command -v arm-none-eabi-gcc && command -v qemu-system-arm \
	   && test "$$(arm-none-eabi-gcc -print-file-name=libc.a)" != libc.a; } >/dev/null 2>&1 \
	  || { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $(EMBEDDED_PKGS); } \
	  || echo "embedded-deps: could not install $(EMBEDDED_PKGS)"

SOURCES := pyproject.toml $(wildcard generator/*.py generator/*/*.py generator/*/*/*.py templates/*/*.jinja templates/*/*.py)

# A plain (non-editable) install, as users get it; redone when a source changes.
$(BIN)/gen-rp: $(SOURCES) | deps
	test -x $(BIN)/pip || $(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q ".[test]"
	@touch $@

# Main job: generate the C for the seed's 3-link arm and show what was written.
run: $(BIN)/gen-rp
	$(BIN)/gen-rp --links $(LINKS)
	@echo; ls -l generated/rp$(LINKS); echo; sed -n '/^#define/,/^int rp$(LINKS)_forward/p' generated/rp$(LINKS)/rp$(LINKS).h

# Everything CI checks: the pytest suite (which also builds and runs tests/c) and ctest,
# one pytest worker per core (pytest-xdist; compiled modules are shared through the cache).
# loadgroup keeps each xdist_group (one shared build) on one worker; the order is
# tests/conftest.py's, longest work first.
XDIST := -n auto --dist loadgroup --no-loadscope-reorder
test: $(BIN)/gen-rp ctest embedded-deps
	$(BIN)/pytest -q $(XDIST)

# The edit loop: everything not marked slow (docs/development.md).
test-fast: $(BIN)/gen-rp
	$(BIN)/pytest -q $(XDIST) -m "not slow"

# The generated C on Cortex-M4F (float) and Cortex-M3 (double) under QEMU: sizes, stack,
# undefined symbols, errors against the host's double, instructions per call (embedded/).
embedded: $(BIN)/gen-rp embedded-deps
	$(BIN)/python embedded/run.py --out build/embedded

# The plain C check of the seed's example, no Python involved.
ctest: | deps
	@mkdir -p build
	$(CC) $(CSTRICT) -Igenerated/rp3 tests/c/test_seed.c generated/rp3/rp3.c -lm -o build/test_seed
	./build/test_seed

# The benchmark (bench/bench.py): gen-rp's C against Pinocchio's C++ and CasADi's generated C.
# It writes its tables between the bench markers of docs/benchmarks.md and the plot docs/bench.png.
# SLEEF (Debian libsleef-dev) binds the sine/cosine hook for the trigonometry floor; valgrind's
# callgrind counts instructions per call.
bench-deps: | deps
	@echo '#include <sleef.h>' | $(CC) -E - >/dev/null 2>&1 \
	  || { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libsleef-dev; }
	@{ command -v valgrind && test -f /usr/include/valgrind/callgrind.h; } >/dev/null 2>&1 \
	  || { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq valgrind; }

# Everything, n = 1..20 (the first run builds Pinocchio's driver, about 3 minutes, and every rp<n>).
bench: $(BIN)/gen-rp bench-deps
	$(BIN)/pip install -q ".[bench]"
	$(BIN)/python bench/bench.py

# Speed and op counts for n <= 6 only, fewer runs (it too rewrites the docs block, saying so).
bench-quick: $(BIN)/gen-rp bench-deps
	$(BIN)/pip install -q ".[bench]"
	$(BIN)/python bench/bench.py --quick

# Also the compile cost of rp30 and rp40 (today minutes each and several GB).
bench-big: $(BIN)/gen-rp bench-deps
	$(BIN)/pip install -q ".[bench]"
	$(BIN)/python bench/bench.py --big

# Rewrite the checked-in C after an intended change of the generator.
goldens: $(BIN)/gen-rp
	for n in 1 2 3; do $(BIN)/gen-rp --links $$n --quiet; done
	$(BIN)/gen-rp --robot examples/mixed.toml --quiet
	git status --short generated

clean:
	rm -rf build $(VENV) *.egg-info

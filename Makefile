# keepout: the two commands are `make demo` and `make test`; both install what is missing first.
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=

.PHONY: all deps build test demo bench test-asan test-tsan test-load test-noros test-all fuzz format lint clean desk-screenshot

all: build

deps:
	@scripts/install-deps.sh

# Configure once (or again when the cache is gone), then build incrementally.
$(BUILD)/CMakeCache.txt: | deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS)

build: deps $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j $(JOBS)

test: build
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

demo: build
	$(BUILD)/bin/keepout demo --out out/demo

# The benchmarks need the thesis's baseline libraries and the peers (VTK, PCL, CGAL): install them,
# then re-configure so that CMake finds them. scripts/bench.sh runs them all and rewrites README's
# make-bench section with their output.
bench: deps
	@scripts/install-deps.sh bench
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS)
	cmake --build $(BUILD) -j $(JOBS)
	scripts/bench.sh $(BUILD) README.md

# The same tests under AddressSanitizer + UndefinedBehaviorSanitizer, and under ThreadSanitizer.
# Line tables only (-g1): a report still names file and line, and the build is much quicker.
SAN_FLAGS = -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -g1 -DNDEBUG" \
  "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O2 -g1 -DNDEBUG"
test-asan: deps
	cmake -S . -B build-asan $(SAN_FLAGS) -DKEEPOUT_SANITIZE=address
	cmake --build build-asan -j $(JOBS)
	ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
	  ctest --test-dir build-asan --output-on-failure -j $(JOBS)

# TSan looks for data races: the test binaries of code that runs on one thread only (the
# simulation, the study's statistics, rendering, file readers, the pointer, the tracker) are
# left out here; ASan and the plain build run them. The closest-point indexes build on two
# threads, so their tests run here. TSAN_ALL=1 runs every test.
TSAN_SKIP = keepout_(sim|study|render|cloud|camera|pointer|tracking|fuzz_regressions)_test
test-tsan: deps
	cmake -S . -B build-tsan $(SAN_FLAGS) -DKEEPOUT_SANITIZE=thread
	cmake --build build-tsan -j $(JOBS)
	TSAN_OPTIONS=halt_on_error=1:suppressions=$(CURDIR)/scripts/tsan.supp \
	  ctest --test-dir build-tsan --output-on-failure -j $(JOBS) $(if $(TSAN_ALL),,-LE '$(TSAN_SKIP)')

# Without ROS 1, as a machine without it builds keepout: the library, the keepout command and their
# tests (no node, no `keepout replay`), even where ROS 1 is installed.
test-noros: deps
	cmake -S . -B build-noros -DCMAKE_BUILD_TYPE=Release -DKEEPOUT_ROS=OFF $(CMAKE_FLAGS)
	cmake --build build-noros -j $(JOBS)
	ctest --test-dir build-noros --output-on-failure -j $(JOBS)

# Every test with both cores busy (a spinning loop per core): a test must not depend on load.
test-load: build
	scripts/with-busy-cores.sh ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

# Everything CI runs, and the two suites it leaves to the developer (they would take CI past its
# 90 minutes): run before resolving an issue.
# The README's picture of `keepout interactive`: the window test's screenshot after the cut, from
# a real window under Xvfb driven by xdotool.
desk-screenshot: build
	KEEPOUT_DESK_SCREENSHOT=$(CURDIR)/docs/images/desk.jpg apps/test/desk_test.sh window \
	  $(BUILD)/bin/keepout $(BUILD)/bin/keepout-test-image-stats

test-all: test test-noros test-load test-asan test-tsan
	$(MAKE) fuzz FUZZ_RUNS=20000

# libFuzzer (clang-14, ASan + UBSan) on every reader of untrusted bytes: fuzz/, scripts/fuzz.sh.
# FUZZ_SECONDS per target, or FUZZ_RUNS inputs per target from a fresh corpus with a fixed seed
# (the same budget on any machine, however busy: CI runs 20000); a failure names the input and
# the command that replays it.
FUZZ_SECONDS ?= 60
FUZZ_RUNS ?=
FUZZ_TARGETS ?=
fuzz:
	@scripts/install-deps.sh fuzz
	CC=clang-14 CXX=clang++-14 cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DKEEPOUT_FUZZ=ON
	cmake --build build-fuzz -j $(JOBS)
	FUZZ_SECONDS=$(FUZZ_SECONDS) FUZZ_RUNS=$(FUZZ_RUNS) FUZZ_TARGETS="$(FUZZ_TARGETS)" scripts/fuzz.sh build-fuzz

format:
	@scripts/install-deps.sh dev
	git ls-files '*.h' '*.cc' | xargs clang-format -i

# clang-tidy over our code, ROS node and fuzz harnesses included (fuzz_target.cc is built only in
# the fuzz build, whose compile commands lint does not read).
lint: build
	@scripts/install-deps.sh dev
	git ls-files 'keepout/*.cc' 'apps/*.cc' 'bench/*.cc' 'ros/*.cc' 'fuzz/*.cc' ':!fuzz/fuzz_target.cc' \
	  | xargs -P $(JOBS) -n 1 clang-tidy -p $(BUILD) --quiet \
	  --extra-arg=-Wno-bitwise-instead-of-logical

clean:
	rm -rf $(BUILD) build-asan build-tsan build-noros build-fuzz out

# Entry points for people and CI. `make demo` and `make test` work on a fresh Debian 12 machine:
# both install the Debian packages first (scripts/install-deps.sh, idempotent).
JOBS ?= $(shell nproc)
BUILD ?= build
CMAKE_FLAGS ?=

.PHONY: deps configure build test demo bench sanitize validate clean

deps:
	bash scripts/install-deps.sh

configure:
	cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS)

build: configure
	cmake --build $(BUILD) -j $(JOBS)

test: deps build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

demo: deps build
	bash examples/run-demo.sh $(BUILD)/bin/magrec

# Monte-Carlo check of the formal sigmas: 100 noise realisations of the example (docs/validation.md).
validate: deps build
	/usr/bin/python3 scripts/validate-monte-carlo.py --magrec $(BUILD)/bin/magrec --runs 100 --jobs $(JOBS) --out $(BUILD)/validate

bench: deps build
	$(BUILD)/bench/magrec_bench --benchmark_counters_tabular=true

# The whole suite under AddressSanitizer + UndefinedBehaviorSanitizer (debug-optimised build).
sanitize: deps
	cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMAGREC_SANITIZE=ON -DMAGREC_BUILD_BENCH=OFF
	cmake --build build-asan -j $(JOBS)
	cd build-asan && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 ctest --output-on-failure -j $(JOBS)

clean:
	rm -rf $(BUILD) build-asan

# libFuzzer harnesses of fuzz/ (clang, ASan + UBSan, build-fuzz): every parser 10 minutes / 30 s.
.PHONY: fuzz fuzz-ci
fuzz: deps
	bash scripts/ci-fuzz.sh 600

fuzz-ci: deps
	bash scripts/ci-fuzz.sh 30

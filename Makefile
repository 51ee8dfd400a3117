# Entry points for people and CI. `make demo` and `make test` work on a fresh Debian 12 machine:
# both install the Debian packages first (scripts/install-deps.sh, idempotent).
JOBS ?= $(shell nproc)
BUILD ?= build
CMAKE_FLAGS ?=

.PHONY: deps configure build test demo demo-real bench sanitize validate sweep ci clean

deps:
	bash scripts/install-deps.sh

# Unity build (CMAKE_UNITY_BUILD: each target's sources compiled 8 at a time as one translation
# unit, so Eigen, gtest, fmt, CLI11 and nlohmann-json are parsed and instantiated once per batch):
# a full build in ~160 s instead of 282 s on 2 cores (measured). CMAKE_FLAGS=-DCMAKE_UNITY_BUILD=OFF
# compiles file by file (quicker rebuilds while editing one file).
configure:
	cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_UNITY_BUILD=ON $(CMAKE_FLAGS)

build: configure
	cmake --build $(BUILD) -j $(JOBS)

test: deps build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

demo: deps build
	bash examples/run-demo.sh $(BUILD)/bin/magrec

# The real-data example: SUCHAI-3's raw magnetometer and TLE (examples/suchai3-2023-09-04).
demo-real: deps build
	bash examples/run-demo-real.sh $(BUILD)/bin/magrec

# Monte-Carlo check of the formal sigmas: 100 noise realisations of the example (docs/validation.md).
validate: deps build
	/usr/bin/python3 scripts/validate-monte-carlo.py --magrec $(BUILD)/bin/magrec --runs 100 --jobs $(JOBS) --out $(BUILD)/validate

# Blind recovery through the CLI on random sessions across issue 5's ranges (a measurement).
sweep: deps build
	/usr/bin/python3 scripts/sweep-recovery.py --magrec $(BUILD)/bin/magrec --sessions 40 --fit-seeds 1,2 --jobs $(JOBS) --out $(BUILD)/sweep

bench: deps build
	$(BUILD)/bench/magrec_bench --benchmark_counters_tabular=true

# The whole suite under AddressSanitizer + UndefinedBehaviorSanitizer (clang -O2, build-asan/).
sanitize: deps
	JOBS=$(JOBS) bash scripts/ci-sanitize.sh

# What .ci/run runs: the suite, the Monte-Carlo check, the suite under the sanitizers, and every
# fuzz harness for 30 s.
ci: test validate sanitize
	JOBS=$(JOBS) bash scripts/ci-fuzz.sh 30

clean:
	rm -rf $(BUILD) build-asan

# libFuzzer harnesses of fuzz/ (clang, ASan + UBSan, in build-asan/): every parser 10 minutes / 30 s.
.PHONY: fuzz fuzz-ci
fuzz: deps
	bash scripts/ci-fuzz.sh 600

fuzz-ci: deps
	bash scripts/ci-fuzz.sh 30

# TAO-Force HIL — the one entry point.
#   make          build everything present (release + sanitizer builds)
#   make test     every test: C/C++ (ctest, release and ASan+UBSan), Python (pytest), the QEMU vcan harness
#   make bench    the benchmarks; each prints p50/p99/p99.9/max
#   make run      one full emulated episode on the embedded default; prints where plots and logs are
#   make fuzz     libFuzzer campaigns on every parser (clang build/fuzz), FUZZ_SECONDS each (fuzz/README.md)
# Set-up (apt packages, .venv with pinned versions, the project's packages installed editable) runs by itself the
# first time and again when its inputs change.

SHELL := /bin/bash
ROOT  := $(abspath .)
PY    := $(ROOT)/.venv/bin/python
BUILD := $(ROOT)/build/release
ASAN  := $(ROOT)/build/asan
FUZZ  := $(ROOT)/build/fuzz
FUZZ_SECONDS ?= 120
FUZZ_TARGETS ?=
JOBS  ?= $(shell nproc)
CMAKE_ARGS := -G Ninja -DTAO_PYTHON=$(PY) -Wno-dev

.PHONY: all setup build build-asan build-fuzz test bench run fuzz fuzz-merge clean
all: build build-asan

.stamps/setup: scripts/setup.sh pyproject.toml $(wildcard deps/*.txt) $(wildcard scripts/setup.d/*.sh)
	@bash scripts/setup.sh
	@mkdir -p .stamps && touch $@
setup: .stamps/setup

build: setup
	@cmake -S . -B $(BUILD) $(CMAKE_ARGS) -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
	@cmake --build $(BUILD) -j $(JOBS)

build-asan: setup
	@cmake -S . -B $(ASAN) $(CMAKE_ARGS) -DCMAKE_BUILD_TYPE=Debug -DTAO_SANITIZE=ON >/dev/null
	@cmake --build $(ASAN) -j $(JOBS)

test: build build-asan
	@bash scripts/run_tests.sh

bench: build
	@bash scripts/run_bench.sh

run: build
	@bash scripts/run.sh

# The libFuzzer build: clang, every library instrumented for coverage + ASan + UBSan; only the fuzz targets are built.
build-fuzz: setup
	@CC=clang CXX=clang++ cmake -S . -B $(FUZZ) $(CMAKE_ARGS) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTAO_FUZZ=ON >/dev/null
	@cmake --build $(FUZZ) -j $(JOBS) --target fuzz_targets

fuzz: build-fuzz
	@FUZZ_SECONDS=$(FUZZ_SECONDS) bash fuzz/run.sh campaign $(FUZZ) $(FUZZ_TARGETS)

fuzz-merge: build-fuzz
	@bash fuzz/run.sh merge $(FUZZ) $(FUZZ_TARGETS)

clean:
	rm -rf build

# TAO-Force HIL — the one entry point.
#   make          build everything present (release + sanitizer builds)
#   make test     every test: C/C++ (ctest, release and ASan+UBSan), Python (pytest), the QEMU vcan harness
#   make bench    the benchmarks; each prints p50/p99/p99.9/max
#   make run      one full emulated episode on the embedded default; prints where plots and logs are
#                 (POLICY=<name>.taow: the trained policy on POLICY_TASK, default pump; see the run target)
#   make demos    the demonstration datasets (config/demos.toml) into out/demos; DEMOS_ARGS="--episodes 4" etc.
#   make fuzz     libFuzzer campaigns on every parser (clang build/fuzz), FUZZ_SECONDS each (fuzz/README.md)
#   make train    every policy variant (base, TAO-Force, DePost, FVLMoE, ablations) on DATA (default out/demos)
#                 into TRAIN_OUT (default out/train); NPROC=N runs it under torchrun; TRAIN_ARGS adds flags
#   make train-synth  the same pipeline end to end on a small synthetic dataset (tiny preset, a few minutes)
#   make eval     the evaluation harness's smoke: Tables I-IV with the shipped weights/, 1 trial per cell
#                 (tools/eval.py; EVAL_ARGS adds flags, e.g. EVAL_ARGS="--trials 30" for the full sweep)
#   make reproduce  demos -> training -> the full evaluation (30 trials per cell) into out/reproduce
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

.PHONY: all setup build build-asan build-fuzz test bench run fuzz fuzz-merge demos infer-lib train train-synth eval \
	reproduce clean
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

# make run: the shipped TAO-Force weights (weights/tao_force.taow, the policy node on the C engine) press the pump,
# ID, seed POLICY_SEED, lockstep HIL with cameras on. POLICY=<name>.taow another bundle, BACKEND=torch, POLICY_TASK;
# POLICY=none the scripted press episode of the slice. RUN_ARGS adds tools/hil_run.py flags.
POLICY      ?= $(ROOT)/weights/tao_force.taow
BACKEND     ?= c
POLICY_TASK ?= pump
POLICY_SEED ?= 100000
RUN_ARGS    ?=
run: build
	@bash scripts/run.sh $(if $(filter-out none,$(POLICY)),--task $(POLICY_TASK) --variant id --seed $(POLICY_SEED) --policy $(POLICY) --backend $(BACKEND)) $(RUN_ARGS)

# The libFuzzer build: clang, every library instrumented for coverage + ASan + UBSan; only the fuzz targets are built.
build-fuzz: setup
	@CC=clang CXX=clang++ cmake -S . -B $(FUZZ) $(CMAKE_ARGS) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTAO_FUZZ=ON >/dev/null
	@cmake --build $(FUZZ) -j $(JOBS) --target fuzz_targets

fuzz: build-fuzz
	@FUZZ_SECONDS=$(FUZZ_SECONDS) bash fuzz/run.sh campaign $(FUZZ) $(FUZZ_TARGETS)

fuzz-merge: build-fuzz
	@bash fuzz/run.sh merge $(FUZZ) $(FUZZ_TARGETS)

demos: build
	@$(PY) tools/make_demos.py $(DEMOS_ARGS)

# Training needs the C engine only (the export's C-vs-torch parity check): configure the release tree, build one target.
DATA      ?= $(ROOT)/out/demos
TRAIN_OUT ?= $(ROOT)/out/train
NPROC     ?= 1
TRAIN_ARGS ?=
TRAIN_CMD = $(if $(filter 1,$(NPROC)),$(PY) -m host_policy.train,$(PY) -m torch.distributed.run --nproc-per-node $(NPROC) --master-addr 127.0.0.1 -m host_policy.train)

infer-lib: setup
	@cmake -S . -B $(BUILD) $(CMAKE_ARGS) -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
	@cmake --build $(BUILD) -j $(JOBS) --target tao_infer

train: infer-lib
	@TAO_BUILD_DIR=$(BUILD) HF_HUB_OFFLINE=1 SVT_LOG=1 scripts/netns.sh $(TRAIN_CMD) --suite --data $(DATA) --out $(TRAIN_OUT) $(TRAIN_ARGS)

train-synth: infer-lib
	@HF_HUB_OFFLINE=1 SVT_LOG=1 $(PY) -m host_policy.data.synthetic $(ROOT)/out/synth-demos --episodes-per-task 4 --frames 90
	@$(MAKE) --no-print-directory train DATA=$(ROOT)/out/synth-demos TRAIN_OUT=$(ROOT)/out/synth-train TRAIN_ARGS="--preset tiny $(TRAIN_ARGS)"

EVAL_ARGS ?=
eval: build
	@HF_HUB_OFFLINE=1 SVT_LOG=1 $(PY) tools/eval.py all --trials 1 --trajectories 2 --peel-episodes 1 \
		--out $(ROOT)/out/eval-smoke/results --cache $(ROOT)/out/eval-smoke $(EVAL_ARGS)

# Everything from scratch: the default demonstrations, every variant trained on them, the full evaluation of the
# new weights (the shipped weights/ stay as they are; compare, or copy out/train/weights/* there to ship them).
reproduce: build
	@$(MAKE) --no-print-directory demos
	@$(MAKE) --no-print-directory train
	@HF_HUB_OFFLINE=1 SVT_LOG=1 $(PY) tools/eval.py all --weights $(TRAIN_OUT)/weights --trials 30 \
		--out $(ROOT)/out/reproduce/results --cache $(ROOT)/out/reproduce $(EVAL_ARGS)

clean:
	rm -rf build

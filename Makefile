# tsrl: `make demo` and `make test` work as the first commands on a fresh Debian 12 machine.
BUILD ?= build
JOBS ?= 2
CMAKE_FLAGS ?=

.PHONY: all setup build test demo bench paper figures format clean

all: build

setup:
	@scripts/setup-debian.sh

$(BUILD)/CMakeCache.txt:
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS)

build: setup $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j$(JOBS)

test: build
	cd $(BUILD) && ctest --no-tests=error --output-on-failure -j$(JOBS)

demo: build
	experiments/scripts/demo.sh $(BUILD)

bench: build
	cmake --build $(BUILD) --target tsrl_benchmarks -j$(JOBS)
	experiments/scripts/bench.sh $(BUILD)

# Every table and figure of the paper's study, both cities, into out/paper (paper.md gathers the
# tables). PAPER_ARGS, e.g. --jobs 4 or --slurm --partition short; TSRL_PAPER_BUDGET=smoke checks
# the chain in a few minutes (out/paper-smoke).
paper: build
	experiments/scripts/paper.sh --build $(BUILD) $(PAPER_ARGS)

# Every figure drawable from what the experiment scripts wrote under out/ (PDF + PNG in out/figures).
figures: setup
	experiments/scripts/figures.sh out

format:
	clang-format -i $$(git ls-files '*.cpp' '*.h')

clean:
	rm -rf $(BUILD)

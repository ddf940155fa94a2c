# magsep top-level Makefile: the README's two commands are `make run` and `make test`.
BUILD ?= build
SAN_BUILD ?= build-asan
JOBS ?= $(shell nproc 2>/dev/null || echo 2)
CASE ?=
OUT ?= out/default

.PHONY: all deps build run test test-asan validate bench clean docs

all: build

deps:
	@bash tools/install-deps.sh

$(BUILD)/CMakeCache.txt:
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release

build: deps $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j $(JOBS)

run: build
	./$(BUILD)/magsep run $(CASE) -o $(OUT) --overwrite
	./$(BUILD)/magsep report $(OUT)

# Whole suite (Release), then the unit tests again under AddressSanitizer + UBSan. The sanitizer
# tree is a Debug build (assertions on) at -O1, ASan's recommended level: every access is still
# checked, and the unit tier runs in about half the time of -O0 (docs/reliability.md, "Test tiers
# and their time").
test: build test-asan
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS) -LE validate

test-asan: deps
	cmake -S . -B $(SAN_BUILD) -DCMAKE_BUILD_TYPE=Debug -DCMAKE_C_FLAGS_DEBUG="-g -O1" -DMS_SANITIZE=ON -DMS_OPENMP=OFF
	cmake --build $(SAN_BUILD) -j $(JOBS)
	cd $(SAN_BUILD) && ctest --output-on-failure -j $(JOBS) -L unit

validate: build
	cd $(BUILD) && ctest --output-on-failure -L validate

bench: build
	./$(BUILD)/magsep bench dem-settle

clean:
	rm -rf $(BUILD) $(SAN_BUILD)

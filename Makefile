# flame3d: a thin wrapper over CMake. `make demo` and `make test` each work on a
# fresh Debian machine: they install the Debian packages they need first.
BUILD      ?= build
TESTBUILD  ?= build-test
PREFIX     ?= /usr/local
JOBS       ?= $(shell nproc 2>/dev/null || echo 2)
OUT        ?= out
PRESET     ?= candle

DEPS = cmake make g++ gcc pkg-config libosmesa6-dev libpng-dev libcmocka-dev \
       librandom123-dev libtomlplusplus-dev python3 binutils
DEPS_EMBED = luajit abigail-tools
DEPS_HARD = valgrind clang-14 libclang-rt-14-dev
DEPS_BENCH = gnuplot-nox

.PHONY: all deps build demo test bench install clean fuzz soak

all: build

# Install only what is missing: `apt-get update` once, then install.
deps:
	@missing=""; for p in $(DEPS) $(DEPS_EMBED) $(DEPS_HARD) $(DEPS_BENCH); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q 'install ok installed' || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends $$missing; \
	fi

$(BUILD)/CMakeCache.txt:
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX=$(PREFIX)

build: $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j $(JOBS)

# The main job: the demo on the embedded default scene (the candle), 240 PNG
# frames and a contact sheet in $(OUT)/$(PRESET).
demo: deps
	$(MAKE) build
	$(BUILD)/flame_demo --preset $(PRESET) --out $(OUT)/$(PRESET)

# Every test, built with warnings as errors; then the whole suite again
# under AddressSanitizer + UndefinedBehaviorSanitizer (any report fails);
# then each libFuzzer target for 30 s (docs/hard-cases.md).
test: deps
	cmake -S . -B $(TESTBUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFLAME_WERROR=ON
	cmake --build $(TESTBUILD) -j $(JOBS)
	cd $(TESTBUILD) && ctest --output-on-failure -j $(JOBS)
	CC=clang-14 CXX=clang++-14 cmake -S . -B $(ASANBUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFLAME_HARD_SANITIZE=ON \
	  -DCMAKE_C_FLAGS="$(SAN_FLAGS)" -DCMAKE_CXX_FLAGS="$(SAN_FLAGS)" \
	  -DCMAKE_EXE_LINKER_FLAGS="$(SAN_LINK)" -DCMAKE_SHARED_LINKER_FLAGS="$(SAN_LINK)"
	cmake --build $(ASANBUILD) -j $(JOBS)
	cd $(ASANBUILD) && $(SAN_ENV) ctest --output-on-failure -j $(JOBS)
	$(MAKE) fuzz FUZZ_SECONDS=30

# The sanitizer build (make test): clang-14's ASan and UBSan (float-cast-
# overflow included: a NaN or huge float turned into an integer), no
# recovery: the first report ends the test with an error. LSan leaks fail too
# (tests/asan.supp: Mesa's own only). Clang, not gcc: gcc 12's UBSan reports
# a false "index out of bounds" on every call through an array of pointers to
# member functions (the simulation's term pipeline). -shared-libasan: one
# runtime for the shared library and the executables (it links with
# --no-undefined). FLAME_POISON_SCRATCH: the arrays that creation reserves
# without writing start as all-ones bytes (NaN) there, so that a read before a
# write shows in the tests (src/buffer.hpp).
ASANBUILD ?= build-asan
SAN_FLAGS = -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined,float-cast-overflow \
            -fno-sanitize-recover=all -DFLAME_POISON_SCRATCH
SAN_LINK  = -fsanitize=address,undefined -shared-libasan -Wl,-rpath,$(shell clang-14 -print-runtime-dir)
SAN_ENV   = ASAN_OPTIONS=detect_leaks=1:detect_stack_use_after_return=1:strict_string_checks=1 \
            LSAN_OPTIONS=suppressions=$(CURDIR)/tests/asan.supp:print_suppressions=0 \
            UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1

# libFuzzer targets (fuzz/), built with clang-14 in build-fuzz, each run for
# FUZZ_SECONDS (all at once); a crash fails and leaves its input in
# build-fuzz/artifacts/ (fuzz/run.sh says what to do with it).
FUZZBUILD    ?= build-fuzz
FUZZ_SECONDS ?= 300
fuzz: deps
	CC=clang-14 CXX=clang++-14 cmake -S fuzz -B $(FUZZBUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo
	cmake --build $(FUZZBUILD) -j $(JOBS) --target fuzz_api fuzz_scene
	sh fuzz/run.sh $(FUZZBUILD) $(FUZZ_SECONDS)

# The long runs of docs/hard-cases.md: the 10^6-substep soak of the candle and
# 10^5 random scenes (make test runs 10^5 substeps and 10^4 scenes).
soak: deps
	cmake -S . -B $(TESTBUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFLAME_WERROR=ON
	cmake --build $(TESTBUILD) -j $(JOBS)
	FLAME_SOAK_SUBSTEPS=1000000 $(TESTBUILD)/tests/test_hard_cases
	FLAME_PROPERTY_SCENES=100000 $(TESTBUILD)/tests/test_property

# Benchmarks: timings live here, never in the tests (quote medians).
bench: deps
	$(MAKE) build
	$(BUILD)/bench_effects
	$(MAKE) bench-performance
	$(MAKE) bench-accuracy

# Speed against the machine's limits and OpenGL's renderer (issue 7,
# docs/performance.md): the interaction kernels and Barnes-Hut, the renderer
# against Mesa's llvmpipe on the same mesh, the cost of each part against N
# (writes docs/performance.csv and docs/performance.png).
.PHONY: bench-performance
bench-performance: deps
	$(MAKE) build
	$(BUILD)/bench_interaction
	$(BUILD)/bench_render
	$(BUILD)/bench_scaling --csv docs/performance.csv
	gnuplot bench/performance.gp

# What accuracy costs (issue 3): every knob against a reference run, then the
# plot; writes docs/accuracy.csv, docs/accuracy.md and docs/accuracy.png.
.PHONY: bench-accuracy
bench-accuracy: deps
	$(MAKE) build
	$(BUILD)/bench_accuracy --csv docs/accuracy.csv --md docs/accuracy.md
	gnuplot bench/accuracy.gp

install: deps
	$(MAKE) build
	cmake --install $(BUILD) --prefix $(PREFIX)

clean:
	rm -rf $(BUILD) $(TESTBUILD) $(ASANBUILD) $(FUZZBUILD) $(OUT)

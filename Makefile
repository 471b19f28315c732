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

.PHONY: all deps build demo test bench install clean

all: build

# Install only what is missing: `apt-get update` once, then install.
deps:
	@missing=""; for p in $(DEPS) $(DEPS_EMBED); do \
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

# Every test, built with warnings as errors.
test: deps
	cmake -S . -B $(TESTBUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFLAME_WERROR=ON
	cmake --build $(TESTBUILD) -j $(JOBS)
	cd $(TESTBUILD) && ctest --output-on-failure -j $(JOBS)

# Benchmarks: timings live here, never in the tests (quote medians).
bench: deps
	$(MAKE) build
	$(BUILD)/bench_effects

install: deps
	$(MAKE) build
	cmake --install $(BUILD) --prefix $(PREFIX)

clean:
	rm -rf $(BUILD) $(TESTBUILD) $(OUT)

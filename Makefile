# The two commands of the README: `make demo` and `make test`. Each installs what is missing,
# builds, and runs.
SHELL := /bin/bash
.PHONY: deps build test demo bench check-asan tidy clean

deps:
	@scripts/install_deps.sh

build: deps
	@scripts/build.sh

test: build
	@scripts/run_tests.sh

demo: build
	@scripts/demo.sh

bench: build
	@scripts/bench.sh

# The core's gtests and a nodelet rostest under AddressSanitizer + UBSan, built in build/asan.
check-asan: deps
	@scripts/check_asan.sh

# clang-tidy (.clang-tidy) on src/, through the build's compile_commands.json.
tidy: build
	@scripts/tidy.sh

clean:
	rm -rf build

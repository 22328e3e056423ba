# The two commands of the README: `make demo` and `make test`. Each installs what is missing,
# builds, and runs.
SHELL := /bin/bash
.PHONY: deps build test demo bench clean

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

clean:
	rm -rf build

# The two set-up commands of the README: `make run` and `make test`.
CARGO ?= cargo
export CARGO_TERM_COLOR ?= never

.PHONY: deps test run bench fmt figures

deps:
	@scripts/ensure-deps.sh

## Everything CI checks: formatting, lints, and the whole test suite.
test: deps
	$(CARGO) fmt --all --check
	$(CARGO) clippy --workspace --all-targets --locked -- -D warnings
	$(CARGO) test --workspace --locked

## The main job. The process graph does not exist yet (see README, "Status").
run: deps
	@echo "make run: nothing to run yet: the process graph (issue 7) has not landed."
	@echo "What works today is the library layer; try: make test, make bench."

## Benchmarks (cargo bench): kinematics and simulator step cost.
bench: deps
	$(CARGO) bench --workspace --locked

fmt:
	$(CARGO) fmt --all

## The Energy Stability figures of the seed's configurations (configs/esm/*.json -> docs/figures/).
figures: deps
	$(CARGO) build --locked -p hexapod-launcher
	@mkdir -p docs/figures
	@for f in configs/esm/*.json; do \
	  n=$$(basename $$f .json); \
	  target/debug/hexapod esm $$f --plot docs/figures/esm-$$n.png > /dev/null && echo "docs/figures/esm-$$n.png"; \
	done

# The two set-up commands of the README: `make run` and `make test`.
CARGO ?= cargo
export CARGO_TERM_COLOR ?= never

.PHONY: deps deps-run test run bench fmt figures golden gait-bench-rough bench-teleop-flood bench-recording soak-recording

## What the tests need (and what running needs): system packages, then Foxglove's client
## libraries for the Foxglove test.
deps:
	@scripts/ensure-deps.sh test
	@cd tests/foxglove-client && npm ci --no-audit --no-fund --ignore-scripts --loglevel=error

## What building and running the stack needs, and nothing more.
deps-run:
	@scripts/ensure-deps.sh run

## Everything CI checks: formatting, lints, and the whole test suite. The service binaries are
## built first: the end-to-end test runs them as separate processes.
test: deps
	$(CARGO) fmt --all --check
	$(CARGO) clippy --workspace --all-targets --locked -- -D warnings
	$(CARGO) build --workspace --bins --locked
	$(CARGO) test --workspace --locked

## The main job: the process graph with the simulated vehicle on the default demo scenario, in
## real time, recorded under recordings/runs/.
run: deps-run
	$(CARGO) build --workspace --bins --release --locked
	target/release/hexapod run --config configs/graph.toml

## Benchmarks: cargo bench (kinematics, simulator, planner, replay), then the graph against the
## raw iceoryx2 hop (hexapod bench, 1 kHz).
bench: deps
	$(CARGO) bench --workspace --locked
	$(CARGO) build --workspace --bins --release --locked
	target/release/hexapod bench

fmt:
	$(CARGO) fmt --all

## The control path's latency with and without a Foxglove /cmd_vel flood (docs/reference.md, "Reliability").
bench-teleop-flood: deps
	$(CARGO) build --workspace --bins --release --locked
	scripts/teleop-flood-bench.sh 2 --config configs/graph.toml --headless

## What recording costs by mode (docs/reference.md, "Recording for the field"): ten minutes of walking
## recorded continuously, as a series within a budget, and as a flight recorder.
bench-recording: deps
	$(CARGO) build --workspace --bins --release --locked
	scripts/recording-bench.sh 600 50

## An hour of simulated driving recorded in 60 s parts within 50 MB (docs/reference.md, "Recording for the
## field"): the series stays within its budget, with a rotation event for every part it drops.
soak-recording: deps
	$(CARGO) build --workspace --bins --release --locked
	scripts/recording-bench.sh 3600 50

## The rough-terrain suite of the gait benchmark (docs/reference.md, "The rough-terrain suite"): steps,
## ditches, rocks and inclines past the step height, every vehicle.
gait-bench-rough: deps
	$(CARGO) build --workspace --bins --release --locked
	target/release/hexapod gait-bench --suite configs/gait-rough.toml --profile default

## The Energy Stability figures of the seed's configurations (configs/esm/*.json -> docs/figures/),
## and Figure 5.17 (the search without the blending function).
figures: deps
	$(CARGO) build --locked -p hexapod-launcher
	@mkdir -p docs/figures
	@for f in configs/esm/*.json; do \
	  n=$$(basename $$f .json); \
	  target/debug/hexapod esm $$f --plot docs/figures/esm-$$n.png > /dev/null && echo "docs/figures/esm-$$n.png"; \
	done
	@target/debug/hexapod esm configs/esm/incline-20.json --no-blend --plot docs/figures/esm-incline-20-no-blend.png > /dev/null && echo "docs/figures/esm-incline-20-no-blend.png (Figure 5.17)"

## Regenerate the golden recordings (recordings/golden/) and the reference frames rendered from
## them (launcher/tests/reference/) after a deliberate change of behaviour;
## the commit must say why. The replay test checks that today's code reproduces them.
## (walk-short-before-gait.mcap is not regenerated: it is a recording made before the [gait]
## table and the Plan's governor_cut existed, kept to show that older recordings still replay.)
golden: deps
	$(CARGO) build --workspace --bins --locked
	@mkdir -p recordings/golden
	@for s in walk-short walk-short-seed stabilize-incline figure-5-30; do \
	  target/debug/hexapod run --lockstep --scenario configs/scenarios/$$s.toml --record recordings/golden/$$s.mcap --overwrite; \
	done
	@rm -f recordings/golden/latest.mcap
	target/debug/hexapod render recordings/golden/walk-short.mcap --tick 2600 -o launcher/tests/reference/walk-short-2600.png
	target/debug/hexapod render recordings/golden/stabilize-incline.mcap --tick 2000 -o launcher/tests/reference/stabilize-incline-2000.png
	target/debug/hexapod render recordings/golden/figure-5-30.mcap --tick 462 -o launcher/tests/reference/figure-5-30-462.png
	target/debug/hexapod render recordings/golden/walk-short.mcap --tick 2600 --console --size 120x40 -o launcher/tests/reference/console-walk-short-2600.png
	cp launcher/tests/reference/console-walk-short-2600.png docs/console.png

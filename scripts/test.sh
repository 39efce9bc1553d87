#!/usr/bin/env bash
# Runs every test of riskrl: the advisor (the riskrl command, riskrl-core and
# riskrl-advise: no libtorch) and the training (riskrl-train and the command's `train`
# feature, with torch 2.13.0 set up by setup-train.sh in the user's cache directory,
# reused when already there). Both use the release profile of the README's run command,
# so the advisor is not built twice, and the shared crates get the same features in
# every build (Cargo.toml), so the training build compiles only tch, torch-sys,
# riskrl-train and the command again. The advisor's tests run on the binary users run:
# a build with `train` links libtorch, whose start-up alone costs about a third of a
# second per command.
set -euo pipefail
cd "$(dirname "$0")/.."

# ONNX Runtime for `propose --model` (from the cache, downloaded on first use).
scripts/setup-ort.sh
# The workspace's default members: riskrl, riskrl-core, riskrl-advise.
cargo test --release --locked

# Training: torch from the cache (installed on first use), then the tch tests.
eval "$(scripts/setup-train.sh --env)"
# riskrl-train's own tests and the command's training tests, in one build: the same packages as
# the advisor's, so that the shared crates keep their features and are not built again.
cargo test --release --locked --features train -p riskrl -p riskrl-train --lib --test train

#!/usr/bin/env bash
# The whole test suite (README command 2): Rust formatting and lints, Rust tests, mutation
# testing of the Rust code changed by the last commit (installs cargo-mutants if missing), the API
# docs, the no_std/no-alloc and no-panic build checks, the callgrind instruction budget, pytest
# against the installed wheel, the x86_64 manylinux wheel (scripts/build-wheels.sh) flown from a
# fresh venv with no Rust on PATH, the Python API reference (pdoc, warnings as errors), then
# the Cortex-M firmware under QEMU (embedded/run.sh, which installs its targets and QEMU).
# Uses ./.venv (created, and the package installed from this checkout, if missing).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TERM_COLOR=never

step() { printf '\n==> %s\n' "$*"; }

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy (all targets, -D warnings)"
cargo clippy --workspace --all-targets --locked -- -D warnings

step "cargo test"
cargo test --workspace --locked

step "indi-core without its adaptive feature (the firmware's configuration): clippy and tests"
# The workspace build unifies indi-core's feature \`adaptive\` in (indi-sim and indi-py enable
# it); this checks the default build of indi-core on its own.
cargo clippy -p indi-core --all-targets --locked -- -D warnings
cargo test -p indi-core --locked

step "mutation testing of the Rust lines changed by the last commit (scripts/mutants-diff.sh: cargo-mutants --in-diff, fails on a missed mutant)"
bash scripts/mutants-diff.sh

step "cargo doc (broken intra-doc links are errors)"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --locked

step "no_std + no-alloc check (staticlib with its own panic handler, outside the workspace)"
cargo build --release --locked --manifest-path ci/nostd-check/Cargo.toml
cargo clippy --release --locked --manifest-path ci/nostd-check/Cargo.toml -- -D warnings
step "link-time no-panic check (ci/nopanic-check: a reachable panic in Controller::step fails the link)"
cargo build --release --locked --manifest-path ci/nopanic-check/Cargo.toml
step "no_std + no-alloc and link-time no-panic checks once more with indi-core's adaptive estimator (feature adaptive, switched on)"
cargo build --release --locked --manifest-path ci/nostd-check/Cargo.toml --features adaptive
cargo clippy --release --locked --manifest-path ci/nostd-check/Cargo.toml --features adaptive -- -D warnings
cargo build --release --locked --manifest-path ci/nopanic-check/Cargo.toml --features adaptive

step "instruction budget per controller step (benches/callgrind.sh: both attitude laws, budgets, quaternion <= euler)"
bash benches/callgrind.sh

step "python package (release wheel) with the test and rotorpy extras into .venv"
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet ".[test,rotorpy]"

step "pytest (against the installed wheel)"
.venv/bin/python -m pytest tests

step "manylinux2014 wheel (scripts/build-wheels.sh, x86_64) installed into a fresh venv and flown with no Rust toolchain on PATH"
rm -rf dist target/wheel-smoke
TARGETS=x86_64-unknown-linux-gnu bash scripts/build-wheels.sh
python3 -m venv target/wheel-smoke
target/wheel-smoke/bin/python -m pip install --quiet dist/indiquad-*manylinux_2_17_x86_64.whl
# Only the venv on PATH: no cargo, rustc or maturin can be found (the venv's python is a
# symlink to the system interpreter, found without PATH).
(
  cd target/wheel-smoke
  export PATH="$PWD/bin"
  for tool in cargo rustc maturin; do
    if command -v "$tool" >/dev/null; then
      echo "wheel smoke test: $tool is on PATH ($(command -v "$tool"))" >&2
      exit 1
    fi
  done
  bin/python -c "import indiquad, sys; assert indiquad.__file__.startswith(sys.prefix), indiquad.__file__"
  bin/indiquad fly --no-plots --out "$PWD/fly-out"
)

step "API reference from the docstrings (scripts/api-docs.sh: pdoc, warnings as errors) into target/api-docs/"
bash scripts/api-docs.sh

step "embedded: Cortex-M4F/M7/M33/M3 firmware under QEMU, digests, ELF and budget checks, hostile-input loop (embedded/run.sh installs its toolchain and QEMU)"
bash embedded/run.sh

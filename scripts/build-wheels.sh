#!/usr/bin/env bash
# Wheels that users can install without a Rust toolchain, written to dist/:
#   - abi3 wheels (one per platform, for every CPython >= 3.9) for x86_64 and aarch64 Linux
#     (aarch64: e.g. the Jetson TX2 of the paper's flight computer), tagged manylinux_2_17
#     (manylinux2014: any glibc >= 2.17), cross-linked with zig (`maturin build --zig`, the
#     `ziglang` package from PyPI), so neither a manylinux container nor an ARM machine is needed;
#   - the sdist.
# CI (scripts/test.sh) builds the x86_64 one and flies it from a fresh venv with no Rust on
# PATH. Needs rustup (each target's standard library is added if missing) and, on the first
# run, network access for pip (maturin, ziglang) and rustup (the aarch64 standard library). Builds in its own venv (WHEEL_VENV, default
# .venv-wheels); TARGETS selects the Rust targets (default: both).
#   bash scripts/build-wheels.sh
#   TARGETS=x86_64-unknown-linux-gnu bash scripts/build-wheels.sh
# Install one with `pip install dist/indiquad-*-manylinux_2_17_<arch>*.whl`.
set -euo pipefail
cd "$(dirname "$0")/.."

VENV=${WHEEL_VENV:-.venv-wheels}
TARGETS=${TARGETS:-"x86_64-unknown-linux-gnu aarch64-unknown-linux-gnu"}

if [ ! -x "$VENV/bin/python" ]; then
  python3 -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet "maturin>=1.7,<2" ziglang
# maturin finds zig through `python -m ziglang` of the interpreter it runs under.
export PATH="$PWD/$VENV/bin:$PATH"

for target in $TARGETS; do
  if ! rustup target list --installed | grep -qx "$target"; then
    rustup target add "$target"
  fi
  echo "== wheel for $target (manylinux2014, abi3) =="
  maturin build --release --locked --strip --zig --target "$target" --compatibility manylinux2014 --out dist
done

echo "== sdist =="
maturin sdist --out dist
ls -l dist

#!/usr/bin/env bash
# Flies the aarch64 wheel (dist/, from scripts/build-wheels.sh) on an x86_64 Debian machine:
# an aarch64 CPython from Debian's arm64 packages (unpacked, not installed), numpy and
# matplotlib aarch64 wheels from PyPI, all run under QEMU's user-mode emulator
# (qemu-aarch64-static, no binfmt needed). It prints `indiquad fly`'s table and checks that a
# flight's metrics are bit-identical to the native x86_64 package's (.venv).
# Not run by CI (it adds the arm64 architecture to dpkg and takes ~2 min). Needs root or sudo
# and network access to Debian and PyPI.
#   TARGETS=aarch64-unknown-linux-gnu bash scripts/build-wheels.sh && bash scripts/aarch64-smoke.sh
set -euo pipefail
cd "$(dirname "$0")/.."

WHEEL=$(ls dist/indiquad-*manylinux_2_17_aarch64.whl)
WORK=${AARCH64_SMOKE_DIR:-target/aarch64-smoke}
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"

if ! dpkg --print-foreign-architectures | grep -qx arm64; then
  $SUDO dpkg --add-architecture arm64
fi
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq qemu-user-static >/dev/null

rm -rf "$WORK" && mkdir -p "$WORK/debs" "$WORK/root"
WORK=$(cd "$WORK" && pwd)
# The interpreter and the libraries it links, unpacked into a sysroot.
(cd "$WORK/debs" && apt-get download -qq \
  python3.11-minimal:arm64 libpython3.11-minimal:arm64 libpython3.11-stdlib:arm64 \
  libc6:arm64 libgcc-s1:arm64 libstdc++6:arm64 zlib1g:arm64 libexpat1:arm64 libffi8:arm64 \
  libssl3:arm64 libbz2-1.0:arm64 liblzma5:arm64 libsqlite3-0:arm64 libuuid1:arm64 \
  libtinfo6:arm64 libncursesw6:arm64 libreadline8:arm64 libcrypt1:arm64)
for d in "$WORK"/debs/*.deb; do dpkg -x "$d" "$WORK/root"; done
# The wheel and its dependencies for aarch64, from PyPI (pip of the host, any platform).
python3 -m venv "$WORK/pip-venv"
"$WORK/pip-venv/bin/python" -m pip install --quiet --upgrade pip
"$WORK/pip-venv/bin/python" -m pip install --quiet --target "$WORK/site" \
  --platform manylinux2014_aarch64 --python-version 3.11 --implementation cp --only-binary=:all: "$WHEEL"

arm_python() {
  PYTHONPATH="$WORK/site" qemu-aarch64-static -L "$WORK/root" "$WORK/root/usr/bin/python3.11" "$@"
}
FLIGHT='import indiquad as iq; f = iq.simulate(iq.trajectories.Lissajous(1.125), seed=3); print(repr(f.metrics))'
arm_python -c "import platform, indiquad; print(platform.machine(), indiquad.__file__)"
arm_python -c "from indiquad import cli; raise SystemExit(cli.main(['fly', '--no-plots', '--out', '$WORK/fly-out']))"
arm=$(arm_python -c "$FLIGHT")
native=$(.venv/bin/python -c "$FLIGHT")
if [ "$arm" != "$native" ]; then
  echo "aarch64 and x86_64 metrics differ:" >&2
  echo "  aarch64: $arm" >&2
  echo "  x86_64:  $native" >&2
  exit 1
fi
echo "aarch64 wheel: flight metrics bit-identical to x86_64 ($arm)"

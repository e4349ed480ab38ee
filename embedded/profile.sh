#!/usr/bin/env bash
# Instructions per controller step by Table I row and by source line, on the Cortex-M4F
# (QEMU mps2-an386 exec trace; see profile.py). Needs what embedded/run.sh installs.
set -euo pipefail
cd "$(dirname "$0")"
cargo build --release --locked -q --target thumbv7em-none-eabihf --bin indi-firmware
ELF=target/thumbv7em-none-eabihf/release/indi-firmware
LOG=$(mktemp)
trap 'rm -f "$LOG"' EXIT
qemu-system-arm -M mps2-an386 -nographic -monitor none -icount shift=0 \
    -semihosting-config enable=on,target=native -kernel "$ELF" \
    -d in_asm,exec,nochain -D "$LOG" >/dev/null
python3 profile.py "$ELF" "$LOG"

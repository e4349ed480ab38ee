#!/usr/bin/env bash
# Instructions per controller step, counted by valgrind's callgrind (deterministic, unlike
# wall-clock time on a shared machine).
#
#   bash benches/callgrind.sh            # table for f32 and f64
#   N1=500 N2=2500 bash benches/callgrind.sh
#
# Builds the release driver `step_count` (benches/rust/src/bin/step_count.rs), which records
# a realistic flight and then steps a fresh controller N times through it. Each precision is
# run with N1 and N2 steps; (Ir(N2) − Ir(N1)) / (N2 − N1) is the cost of one step with the
# recording, start-up and exit cancelled exactly. Exits 1 if a figure is over the budget
# (instructions per step, see benches/README.md): BUDGET_F32 / BUDGET_F64 for the quaternion
# law (the default), BUDGET_F32_EULER / BUDGET_F64_EULER for the CDC paper's Euler law.
set -euo pipefail

cd "$(dirname "$0")/.."
N1=${N1:-1000}
N2=${N2:-6000}
BUDGET_F32=${BUDGET_F32:-4500}
BUDGET_F64=${BUDGET_F64:-5080}
BUDGET_F32_EULER=${BUDGET_F32_EULER:-5100}
BUDGET_F64_EULER=${BUDGET_F64_EULER:-6200}

if ! command -v valgrind >/dev/null; then
    # A fresh CI machine may lack it: install it from Debian (as embedded/run.sh does for QEMU).
    SUDO=""
    [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    command -v apt-get >/dev/null || { echo "valgrind not found and no apt-get" >&2; exit 2; }
    echo "apt-get install valgrind"
    $SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq valgrind >/dev/null
fi
cargo build --release -q -p indiquad-benches --bin step_count
BIN=target/release/step_count
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT

# Total instructions executed ("Collected" line of callgrind's summary).
count() {
    valgrind --tool=callgrind --callgrind-out-file="$OUT/cg.%p" "$BIN" "$1" "$2" "$3" \
        2>"$OUT/log" >/dev/null
    awk '/Collected :/ {print $NF}' "$OUT/log"
}

# Both attitude laws; the budget applies to each, and the quaternion law (the default) must
# cost no more than the Euler law of the CDC paper at the same precision.
printf '%-9s %-11s %12s %12s %16s %10s %s\n' precision law "Ir(N=$N1)" "Ir(N=$N2)" "instr./step" budget verdict
status=0
for p in f32 f64; do
    for law in euler quaternion; do
        a=$(count "$p" "$N1" "$law")
        b=$(count "$p" "$N2" "$law")
        per=$(( (b - a) / (N2 - N1) ))
        case "$p/$law" in
        f32/quaternion) budget=$BUDGET_F32 ;;
        f64/quaternion) budget=$BUDGET_F64 ;;
        f32/euler) budget=$BUDGET_F32_EULER ;;
        *) budget=$BUDGET_F64_EULER ;;
        esac
        verdict=ok
        if [ "$per" -gt "$budget" ]; then verdict="OVER BUDGET"; status=1; fi
        if [ "$law" = quaternion ]; then
            if [ "$per" -gt "$euler" ]; then verdict="$verdict; MORE than euler ($euler)"; status=1
            else verdict="$verdict; $(( 100 * per / euler ))% of euler"; fi
        else
            euler=$per
        fi
        printf '%-9s %-11s %12d %12d %16d %10d %s\n' "$p" "$law" "$a" "$b" "$per" "$budget" "$verdict"
    done
done
exit $status

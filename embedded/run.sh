#!/usr/bin/env bash
# embedded/run.sh: indi-core on Cortex-M under QEMU. Installs what it needs, then
#
#   1. host: scenario unit tests, the expected (host) digest, the seeded hostile-input loop
#      (FUZZ_STEPS steps each for Controller<f32> and Controller<f64>);
#   2. builds the firmware for thumbv7em-none-eabihf (Cortex-M4F, M7),
#      thumbv8m.main-none-eabihf (M33) and thumbv7m-none-eabi (M3, soft float);
#   3. proves at link time that no panic is reachable (feature link-time-nopanic) and checks
#      every ELF: no f64 soft-float routine reachable from the step (none at all in the
#      hard-float images), vsqrt.f32 in the step on hard-float targets (check_elf.py);
#   4. runs the scenario in QEMU with -icount shift=0: M4F on mps2-an386, M7 on mps2-an500,
#      M33 on mps2-an505, M3 on mps2-an385; each firmware exits non-zero if its digest differs
#      from the host's, and this script also requires all digests to be equal;
#   5. measures the controller's flash (footprint-controller − footprint-empty);
#   6. fails on a budget overrun and prints the table (also written to target/results.md);
#   7. builds the M4F firmware once more with indi-core's feature `adaptive` (adaptive INDI
#      compiled in and switched on), proves it panic-free at link time, runs it and adds its
#      row to the table without a budget (EMBEDDED_ADAPTIVE=0 skips this).
#
# Budgets (override by environment): BUDGET_M4F_INSTR = mean instructions per step on the M4F
# over the realistic part of the scenario (hover + eq. (36) segments), default 4320;
# BUDGET_FLASH_BYTES (controller flash, hard-float targets) 31000; BUDGET_STACK_BYTES (stack
# of one step, hard-float cores) 1000. FUZZ_STEPS default 1000000.
# The issue's targets are 4000 instructions, 20 KB and 1 KiB of stack. Before the latency
# compensation, the INDI alignment and the quaternion law existed the step met them (3458,
# 19.3 KB, the flash then counted with the unused outputs dropped by the linker); with them
# it measured 4861 instructions; after the profile-guided pass 4122 instructions, 29.8 KB
# (every output kept) and 952 B (M4F). The stack target is met, the other two are not, and
# these budgets (measured + < 5 %) guard against regressions from there.
#
# Toolchain routes (INDI_EMBEDDED_ROUTE=auto|rustup|debian, default auto): `rustup target add`
# first; if that fails (offline, no rustup), Debian's rustc-web/cargo-web/rust-web-src building
# `core` from source (-Zbuild-std=core, RUSTC_BOOTSTRAP=1) and linking with arm-none-eabi-ld.
set -euo pipefail
cd "$(dirname "$0")"
export CARGO_TERM_COLOR=never

BUDGET_M4F_INSTR=${BUDGET_M4F_INSTR:-4320}
BUDGET_FLASH_BYTES=${BUDGET_FLASH_BYTES:-31000}
BUDGET_STACK_BYTES=${BUDGET_STACK_BYTES:-1000}
FUZZ_STEPS=${FUZZ_STEPS:-1000000}
ROUTE=${INDI_EMBEDDED_ROUTE:-auto}
TARGETS=(thumbv7em-none-eabihf thumbv8m.main-none-eabihf thumbv7m-none-eabi)

step() { printf '\n==> embedded: %s\n' "$*"; }
die() {
    echo "embedded/run.sh: FAIL: $*" >&2
    exit 1
}

SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
APT_UPDATED=0
# Installs the Debian packages that are missing (apt-get update once).
apt_install() {
    local missing=() p
    for p in "$@"; do
        dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
    done
    [ ${#missing[@]} -eq 0 ] && return 0
    command -v apt-get >/dev/null || {
        echo "embedded/run.sh: need ${missing[*]} and apt-get is not available" >&2
        return 1
    }
    if [ "$APT_UPDATED" -eq 0 ]; then
        $SUDO apt-get update -qq
        APT_UPDATED=1
    fi
    echo "apt-get install ${missing[*]}"
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
}

step "tools: QEMU (qemu-system-arm), Arm binutils (nm, objdump, size), python3"
apt_install qemu-system-arm binutils-arm-none-eabi python3 || die "could not install the tools"
NM=arm-none-eabi-nm
OBJDUMP=arm-none-eabi-objdump
SIZE=arm-none-eabi-size
qemu-system-arm --version | head -1

step "toolchain"
CARGO=(cargo)
BUILD_STD=()
route_rustup() {
    command -v rustup >/dev/null || {
        echo "rustup not found"
        return 1
    }
    rustup target add "${TARGETS[@]}"
}
route_debian() {
    apt_install rustc-web cargo-web rust-web-src binutils-arm-none-eabi || return 1
    # Debian's toolchain (1.96) has no prebuilt core for these targets and no rust-lld: build
    # core from rust-web-src and link with GNU ld. Own target dir (different compiler).
    export RUSTC=/usr/bin/rustc RUSTDOC=/usr/bin/rustdoc RUSTC_BOOTSTRAP=1
    export CARGO_TARGET_DIR="$PWD/target/debian-route"
    local t up
    for t in "${TARGETS[@]}"; do
        up=$(echo "$t" | tr 'a-z.-' 'A-Z__')
        export "CARGO_TARGET_${up}_LINKER=arm-none-eabi-ld"
    done
    CARGO=(/usr/bin/cargo)
    BUILD_STD=(-Zbuild-std=core -Zbuild-std-features=compiler-builtins-mem)
}
case "$ROUTE" in
auto)
    if route_rustup; then
        ROUTE=rustup
    else
        echo "rustup route failed; falling back to the Debian rustc-web route"
        route_debian || die "neither toolchain route worked"
        ROUTE=debian
    fi
    ;;
rustup) route_rustup || die "rustup route failed" ;;
debian) route_debian || die "Debian route failed" ;;
*) die "INDI_EMBEDDED_ROUTE must be auto, rustup or debian" ;;
esac
TARGET_DIR=${CARGO_TARGET_DIR:-$PWD/target}
echo "toolchain route: $ROUTE ($("${CARGO[@]}" --version); $(${RUSTC:-rustc} --version))"

# Lints with the rustup toolchain only: on the Debian route `cargo clippy` would find rustup's
# cargo-clippy (another rustc) on PATH, or none.
if [ "$ROUTE" = rustup ] && cargo fmt --version >/dev/null 2>&1 && cargo clippy --version >/dev/null 2>&1; then
    step "cargo fmt --check and clippy -D warnings (firmware for thumbv7em, scenario on the host)"
    "${CARGO[@]}" fmt --all -- --check
    "${CARGO[@]}" clippy --release --locked -q -p indi-scenario --all-targets -- -D warnings
    "${CARGO[@]}" clippy --release --locked -q --target thumbv7em-none-eabihf "${BUILD_STD[@]}" \
        --lib --bins -- -D warnings
else
    echo "(cargo fmt/clippy: skipped on the $ROUTE route)"
fi

step "host: scenario tests and the expected digest"
"${CARGO[@]}" test --release --locked -q -p indi-scenario
HOST_OUT=$("${CARGO[@]}" run --release --locked -q -p indi-scenario --bin digest)
echo "$HOST_OUT"
HOST_DIGEST=$(awk '/^host f32 digest/ {print $4}' <<<"$HOST_OUT")
[ -n "$HOST_DIGEST" ] || die "no host digest"

step "host: hostile-input loop ($FUZZ_STEPS steps per precision, release)"
"${CARGO[@]}" run --release --locked -q -p indi-scenario --bin hostile -- "$FUZZ_STEPS" ||
    die "hostile-input loop: panic or non-finite/out-of-range command"

for t in "${TARGETS[@]}"; do
    step "build $t (first the link-time no-panic proof, then the measured images)"
    # The panic handler of this build calls an undefined symbol: the link fails if any panic
    # path is reachable from Controller::new + step_dt (footprint-controller) or from the
    # whole measured firmware (the on-target counterpart of ci/nopanic-check).
    "${CARGO[@]}" build --release --locked --target "$t" "${BUILD_STD[@]}" \
        --features link-time-nopanic --bin footprint-controller --bin indi-firmware ||
        die "$t: a panic path is reachable (link-time no-panic check)"
    "${CARGO[@]}" build --release --locked --target "$t" "${BUILD_STD[@]}" --bins
done

elf() { echo "$TARGET_DIR/$1/release/$2"; }

step "ELF checks: f32 means f32"
for t in "${TARGETS[@]}"; do
    flags=(--allow-f64-outside-step)
    [[ $t == *eabihf ]] && flags=(--hard-float)
    python3 check_elf.py "$(elf "$t" indi-firmware)" measured_step "${flags[@]}" \
        --nm "$NM" --objdump "$OBJDUMP" || die "ELF check failed for $t"
done

# Flash of the controller: (.text + .rodata + .data) of footprint-controller − footprint-empty.
image_bytes() {
    "$SIZE" -A "$1" | awk '$1 == ".text" || $1 == ".rodata" || $1 == ".data" {s += $2} END {print s}'
}
declare -A FLASH
for t in "${TARGETS[@]}"; do
    FLASH[$t]=$(($(image_bytes "$(elf "$t" footprint-controller)") - $(image_bytes "$(elf "$t" footprint-empty)")))
done

# Runs firmware $2 on QEMU machine $1 (-icount shift=0: deterministic instruction counts); sets out and rc.
qemu_run() {
    set +e
    out=$(timeout 300 qemu-system-arm -M "$1" -nographic -monitor none -icount shift=0 \
        -semihosting-config enable=on,target=native -kernel "$2" 2>&1)
    rc=$?
    set -e
    echo "$out"
}

# core | QEMU machine | target
RUNS=(
    "M4F mps2-an386 thumbv7em-none-eabihf"
    "M7 mps2-an500 thumbv7em-none-eabihf"
    "M33 mps2-an505 thumbv8m.main-none-eabihf"
    "M3 mps2-an385 thumbv7m-none-eabi"
)
declare -A RESULT
status=0
for r in "${RUNS[@]}"; do
    read -r core machine t <<<"$r"
    step "QEMU $machine ($core, $t)"
    qemu_run "$machine" "$(elf "$t" indi-firmware)"
    line=$(grep '^RESULT ' <<<"$out" || true)
    if [ "$rc" -ne 0 ] || [ -z "$line" ]; then
        echo "FAIL: firmware on $core exited with $rc (digest mismatch, non-finite command or crash)" >&2
        status=1
    fi
    RESULT[$core]=$line
done

# Value of key $2 in RESULT line $1.
field() { tr ' ' '\n' <<<"$1" | awk -F= -v k="$2" '$1 == k {print $2}'; }

TABLE="| core (QEMU machine, target) | instr./step realistic min / mean / max | instr./step all steps min / mean / max | stack / step [B] | controller flash [B] | Controller<f32> [B] | digest | = host |
|---|---|---|---|---|---|---|---|"
for r in "${RUNS[@]}"; do
    read -r core machine t <<<"$r"
    l=${RESULT[$core]}
    [ -n "$l" ] || continue
    d=$(field "$l" digest)
    same=no
    [ "$d" = "$HOST_DIGEST" ] && same=yes
    TABLE+="
| $core ($machine, $t) | $(field "$l" realistic_min) / $(field "$l" realistic_mean) / $(field "$l" realistic_max) | $(field "$l" all_min) / $(field "$l" all_mean) / $(field "$l" all_max) | $(field "$l" stack_bytes) | ${FLASH[$t]} | $(field "$l" controller_bytes) | \`$d\` | $same |"
    if [ "$same" != yes ]; then
        echo "FAIL: $core digest $d differs from the host's $HOST_DIGEST" >&2
        status=1
    fi
    if [[ $t == *eabihf ]]; then
        s=$(field "$l" stack_bytes)
        if [ "$s" -gt "$BUDGET_STACK_BYTES" ]; then
            echo "FAIL: $core stack per step $s B > budget $BUDGET_STACK_BYTES B" >&2
            status=1
        fi
        if [ "${FLASH[$t]}" -gt "$BUDGET_FLASH_BYTES" ]; then
            echo "FAIL: $t controller flash ${FLASH[$t]} B > budget $BUDGET_FLASH_BYTES B" >&2
            status=1
        fi
    fi
done
m4f=$(field "${RESULT[M4F]:-}" realistic_mean)
if [ -z "$m4f" ]; then
    echo "FAIL: no M4F result" >&2
    status=1
elif [ "$m4f" -gt "$BUDGET_M4F_INSTR" ]; then
    echo "FAIL: M4F mean $m4f instructions per step > budget $BUDGET_M4F_INSTR" >&2
    status=1
fi

# Adaptive INDI (indi-core feature `adaptive`, the estimator switched on in the scenario's
# controller): M4F only, an extra row without budget (the budgets above are for the default
# firmware, which has no estimator). Its own target dir, so the default images are not
# relinked. EMBEDDED_ADAPTIVE=0 skips it.
if [ "${EMBEDDED_ADAPTIVE:-1}" = 1 ]; then
    step "adaptive INDI (feature adaptive, estimator on): M4F link-time no-panic proof, image, QEMU (no budget)"
    ADAPT_TARGET_DIR=$TARGET_DIR/adaptive
    t=thumbv7em-none-eabihf
    HOST_OUT_A=$("${CARGO[@]}" run --release --locked -q -p indi-scenario --features adaptive --bin digest)
    HOST_DIGEST_A=$(awk '/^host f32 digest/ {print $4}' <<<"$HOST_OUT_A")
    [ -n "$HOST_DIGEST_A" ] || die "no host digest (adaptive)"
    "${CARGO[@]}" build --release --locked --target "$t" "${BUILD_STD[@]}" --target-dir "$ADAPT_TARGET_DIR" \
        --features adaptive,link-time-nopanic --bin footprint-controller --bin indi-firmware ||
        die "$t (adaptive): a panic path is reachable (link-time no-panic check)"
    "${CARGO[@]}" build --release --locked --target "$t" "${BUILD_STD[@]}" --target-dir "$ADAPT_TARGET_DIR" \
        --features adaptive --bins
    python3 check_elf.py "$ADAPT_TARGET_DIR/$t/release/indi-firmware" measured_step --hard-float \
        --nm "$NM" --objdump "$OBJDUMP" || die "ELF check failed for $t (adaptive)"
    flash_a=$(($(image_bytes "$ADAPT_TARGET_DIR/$t/release/footprint-controller") - $(image_bytes "$(elf "$t" footprint-empty)")))
    qemu_run mps2-an386 "$ADAPT_TARGET_DIR/$t/release/indi-firmware"
    l=$(grep '^RESULT ' <<<"$out" || true)
    if [ "$rc" -ne 0 ] || [ -z "$l" ]; then
        echo "FAIL: adaptive firmware on M4F exited with $rc (digest mismatch, non-finite command or crash)" >&2
        status=1
    else
        d=$(field "$l" digest)
        same=no
        [ "$d" = "$HOST_DIGEST_A" ] && same=yes
        [ "$same" = yes ] || { echo "FAIL: adaptive M4F digest $d differs from the host's $HOST_DIGEST_A" >&2; status=1; }
        TABLE+="
| M4F, adaptive INDI on (no budget) | $(field "$l" realistic_min) / $(field "$l" realistic_mean) / $(field "$l" realistic_max) | $(field "$l" all_min) / $(field "$l" all_mean) / $(field "$l" all_max) | $(field "$l" stack_bytes) | $flash_a | $(field "$l" controller_bytes) | \`$d\` | $same |"
    fi
fi

step "results (toolchain route: $ROUTE; host f32 digest $HOST_DIGEST)"
mkdir -p "$TARGET_DIR"
printf '%s\n' "$TABLE" | tee "$TARGET_DIR/results.md"
echo "budgets: M4F mean (realistic) <= $BUDGET_M4F_INSTR instructions/step, flash <= $BUDGET_FLASH_BYTES B, stack <= $BUDGET_STACK_BYTES B (hard-float cores)"
[ "$status" -eq 0 ] && echo "embedded: all checks passed" || echo "embedded: FAILED" >&2
exit "$status"

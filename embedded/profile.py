#!/usr/bin/env python3
"""Where the instructions of one controller step go, on the Cortex-M itself.

    bash embedded/profile.sh            # builds the M4F firmware, traces it, prints the tables

QEMU (`-icount shift=0 -d in_asm,exec,nochain`) logs every translated block with its
instructions and every execution of a block. This script replays that log, keeps the blocks
executed inside `Controller::step_dt` when the scenario's measured step calls it (not the
flight-loop example's), attributes each executed instruction to its source line with
`addr2line -i` (the innermost frame in indi-core, since LTO inlines most of the step), and
prints instructions per step by Table I row and by source line, over the realistic steps
(hover + eq. (36), the steps embedded/run.sh budgets) and over all steps.

A development tool: not run by CI (the trace of the scenario is about 0.6 GB).
"""
import collections
import re
import subprocess
import sys

# Scenario segments in step order (embedded/scenario: hover 200, aggressive 800, ...); the
# first REALISTIC steps are the ones embedded/run.sh budgets.
REALISTIC = 1000

# Function (last path segment, closures stripped) -> the row of Table I it belongs to.
ROWS = {
    "latency_row": "timing: latency compensation + alignment (TCST V-A)",
    "lpf_row": "LPF row: Butterworth on IMU and motor speeds",
    "position_row": "(16), (17) position/velocity PD",
    "linear_accel_row": "(18)-(23) linear INDI",
    "attitude_row": "attitude law + flatness feed-forward",
    "euler_attitude": "attitude law + flatness feed-forward",
    "quaternion_attitude": "attitude law + flatness feed-forward",
    "angular_accel_row": "(31)-(33) angular INDI",
    "allocation_row": "(34) Newton inversion + saturation priority",
    "newton": "(34) Newton inversion + saturation priority",
    "newton_step": "(34) Newton inversion + saturation priority",
    "prioritize": "(34) Newton inversion + saturation priority",
    "invert": "(34) Newton inversion + saturation priority",
    "motor_row": "(35) motor-speed integral control",
    "validate_inputs": "input screening (hold last valid)",
}


def symbols(elf):
    out = subprocess.run(["arm-none-eabi-nm", "-S", "-C", elf], capture_output=True, text=True, check=True).stdout
    syms = {}
    for line in out.splitlines():
        p = line.split(None, 3)
        if len(p) == 4 and p[2] in "tT":
            syms[p[3]] = (int(p[0], 16), int(p[0], 16) + int(p[1], 16))
    return syms


def replay(log, step_entry, callers):
    """Per executed instruction address: (count in realistic steps, count in all steps)."""
    blocks, cur, inside, steps = {}, [], False, 0
    real, every = collections.Counter(), collections.Counter()
    prev_in_caller = False
    with open(log) as f:
        for line in f:
            if line.startswith("0x"):
                cur.append(int(line[:10], 16))
            elif line.startswith("IN:"):
                cur = []
            elif line.startswith("Trace"):
                m = re.match(r"Trace \d+: (0x[0-9a-f]+) \[[0-9a-f]+/([0-9a-f]+)/", line)
                host, pc = m.group(1), int(m.group(2), 16)
                if cur:
                    blocks[host], cur = cur, []
                in_caller = any(a <= pc < b for a, b in callers.values())
                in_demo = callers["demo"][0] <= pc < callers["demo"][1]
                if pc == step_entry and not inside and not prev_in_caller:
                    inside, steps = True, steps + 1
                elif in_caller:
                    inside = False
                prev_in_caller = in_demo
                if inside:
                    for a in blocks.get(host, []):
                        every[a] += 1
                        if steps <= REALISTIC:
                            real[a] += 1
    return real, every, steps


def locate(elf, addrs):
    """Address -> (row, source line): the outermost row function, the innermost indi-core line."""
    out = subprocess.run(
        ["arm-none-eabi-addr2line", "-a", "-i", "-f", "-C", "-e", elf] + [hex(a) for a in addrs],
        capture_output=True, text=True, check=True,
    ).stdout.splitlines()
    frames, a, res = [], None, {}
    for line in out + ["0x00000000"]:
        if re.fullmatch(r"0x[0-9a-f]{8}", line):
            if a is not None:
                pairs = list(zip(frames[0::2], frames[1::2]))
                row = "step_dt (outputs, status, glue)"
                for fn, _ in reversed(pairs):
                    name = re.sub(r"::\{\{closure\}\}", "", fn)
                    while "<" in name and name != (name := re.sub(r"<[^<>]*>", "", name)):
                        pass
                    name = name.split("::")[-1]
                    if name in ROWS:
                        row = ROWS[name]
                        break
                    if name in ("atan2", "asin", "sin_cos", "sqrt"):
                        row = f"math32::{name} (attitude law)"
                src = next((loc for _, loc in pairs if "indi-core/src/" in loc), pairs[0][1] if pairs else "?")
                res[a] = (row, re.sub(r" \(discriminator.*", "", src.split("indi-core/src/")[-1]))
            a, frames = int(line, 16), []
        else:
            frames.append(line)
    return res


def main():
    elf, log = sys.argv[1], sys.argv[2]
    syms = symbols(elf)
    entry = syms["indi_core::pipeline::Controller<T>::step_dt"][0]
    callers = {"main": syms["indi_firmware::__cortex_m_rt_main"], "demo": syms["indi_firmware::flight_loop::demo"]}
    real, every, steps = replay(log, entry, callers)
    where = locate(elf, sorted(every))
    n_real, n_all = min(steps, REALISTIC), steps
    by_row_r, by_row_a, by_line = collections.Counter(), collections.Counter(), collections.Counter()
    for a, n in every.items():
        row, src = where.get(a, ("?", "?"))
        by_row_a[row] += n
        by_row_r[row] += real[a]
        by_line[src] += real[a]
    print(f"{steps} steps traced; instructions per step: realistic {sum(real.values()) / n_real:.0f}, all {sum(every.values()) / n_all:.0f}")
    print(f"\n| row | realistic | all steps |\n|---|---:|---:|")
    for row, n in by_row_r.most_common():
        print(f"| {row} | {n / n_real:.0f} | {by_row_a[row] / n_all:.0f} |")
    print("\nsource lines (realistic steps, instructions per step):")
    for src, n in by_line.most_common(30):
        print(f"{n / n_real:8.1f}  {src}")


if __name__ == "__main__":
    main()

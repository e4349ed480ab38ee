#!/usr/bin/env python3
"""ELF checks for the firmware (embedded/run.sh): "f32 means f32".

usage: check_elf.py ELF ENTRY_SUBSTRING [--hard-float] [--allow-f64-outside-step]
                    [--nm NM] [--objdump OBJDUMP]

1. No f64 soft-float routine anywhere in the image: no symbol named __aeabi_d* (dadd, dmul,
   ddiv, dcmp*, d2f, d2iz, ...) or with the libgcc names (__adddf3, __muldf3, __truncdfsf2 ...).
2. From the entry function (e.g. `measured_step`, which wraps Controller<f32>::step), follow
   every direct call and branch to another function in the disassembly: no reachable function
   may be an f64 routine, including the conversions into f64 (__aeabi_f2d, __aeabi_i2d, ...).
3. With --hard-float: the reachable code contains `vsqrt.f32` (the hardware square root) and
   never calls libm's software sqrtf.

Prints a one-line summary; exits 1 on any violation.
"""
import argparse
import re
import subprocess
import sys

F64 = re.compile(
    r"^(__aeabi_d\w+|__aeabi_[fil]2d|__aeabi_ui2d|__aeabi_ul2d|__\w*df[23]|__\w*dfsf2|"
    r"__\w*sfdf2|__fix\w*df\w*|__float\w*df)$"
)
SOFT_SQRT = re.compile(r"libm4math4sqrt5sqrtf|^sqrtf$")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("elf")
    ap.add_argument("entry")
    ap.add_argument("--hard-float", action="store_true")
    ap.add_argument("--allow-f64-outside-step", action="store_true",
                    help="only check reachability (soft-float M3: construction converts the "
                         "f64 paper defaults with __aeabi_d2f)")
    ap.add_argument("--nm", default="arm-none-eabi-nm")
    ap.add_argument("--objdump", default="arm-none-eabi-objdump")
    a = ap.parse_args()

    bad = []
    syms = subprocess.run([a.nm, a.elf], capture_output=True, text=True, check=True).stdout
    names = {ln.split()[-1] for ln in syms.splitlines() if ln.split()}
    image_f64 = sorted(n for n in names if F64.match(n) and not re.match(r"^__aeabi_[fil]2d|__aeabi_u[il]2d", n))
    if image_f64 and not a.allow_f64_outside_step:
        bad.append("f64 soft-float routines in the image: " + ", ".join(image_f64))

    dis = subprocess.run([a.objdump, "-d", "--no-show-raw-insn", a.elf],
                         capture_output=True, text=True, check=True).stdout
    funcs, cur = {}, None
    head = re.compile(r"^[0-9a-f]+ <([^>]+)>:$")
    call = re.compile(r"\s(bl|blx|b|b\.w|b\.n|beq\.w|bne\.w|b\w\w\.w|cbz|cbnz)\s.*<([^>+]+)(\+0x[0-9a-f]+)?>")
    for line in dis.splitlines():
        m = head.match(line)
        if m:
            cur = m.group(1)
            funcs[cur] = {"calls": set(), "vsqrt": 0, "insns": 0, "indirect": 0}
            continue
        if cur is None or not re.match(r"^\s*[0-9a-f]+:\s", line):
            continue
        f = funcs[cur]
        f["insns"] += 1
        if "vsqrt.f32" in line:
            f["vsqrt"] += 1
        if re.search(r"\sblx\s+r\d+", line):
            f["indirect"] += 1
        m = call.search(line)
        if m and m.group(2) != cur:
            f["calls"].add(m.group(2))

    entries = [n for n in funcs if a.entry in n]
    if not entries:
        print(f"check_elf: entry '{a.entry}' not found in {a.elf}", file=sys.stderr)
        return 1
    seen, todo = set(), list(entries)
    while todo:
        n = todo.pop()
        if n in seen or n not in funcs:
            continue
        seen.add(n)
        todo.extend(funcs[n]["calls"])
    reach_f64 = sorted(n for n in seen if F64.match(n))
    reach_soft_sqrt = sorted(n for n in seen if SOFT_SQRT.search(n))
    vsqrt = sum(funcs[n]["vsqrt"] for n in seen)
    insns = sum(funcs[n]["insns"] for n in seen)
    indirect = sum(funcs[n]["indirect"] for n in seen)
    if reach_f64:
        bad.append("f64 routines reachable from the step: " + ", ".join(reach_f64))
    if a.hard_float and reach_soft_sqrt:
        bad.append("software sqrtf reachable from the step: " + ", ".join(reach_soft_sqrt))
    if a.hard_float and vsqrt == 0:
        bad.append("no vsqrt.f32 in the step's code")
    if indirect:
        bad.append(f"{indirect} indirect calls in the step's code (call graph incomplete)")
    print(
        f"check_elf {a.elf.split('/')[-1]}: step reaches {len(seen)} functions, {insns} "
        f"instructions of code, {vsqrt} vsqrt.f32, f64 routines in image: {len(image_f64)}, "
        f"reachable f64 routines: {len(reach_f64)} -> {'FAIL' if bad else 'ok'}"
    )
    for b in bad:
        print("  " + b, file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

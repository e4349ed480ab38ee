"""``indiquad sweep``: a Monte-Carlo campaign over seeds and plant perturbations.

Each run flies eq. (36) (one lap by default) in the realistic plant with a randomly perturbed
true vehicle and wind: mass ×U(1 − m, 1 + m), inertia per axis ×U(1 − i, 1 + i), k_τ per
motor ×U(1 − k, 1 + k), mean wind of random direction and speed U(0, w) m/s in the horizontal
plane, and a fresh sensor/gust seed. The perturbations are drawn from ``--seed`` with numpy, so
a campaign is reproducible. The flights run in parallel through
:func:`indiquad.simulate_many` (metrics only).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import os
import sys
import time
from collections.abc import Sequence
from typing import Any, Union

import numpy as np

from ._argtypes import positive_float, positive_int
from ._table import render
from .batch import simulate_many
from .errors import FlightDivergedError
from .simulation import Metrics, Plant
from .trajectories import Lissajous


#: The seeds the default gains were tuned on. The reporting seeds of ``indiquad
#: table2`` (default 0–9) and ``indiquad sensitivity`` (default 0–2) are disjoint from them.
TUNING_SEEDS = range(100, 105)
TUNING_SEEDS_TEXT = f"{TUNING_SEEDS[0]}–{TUNING_SEEDS[-1]}"


def seed_note(seeds: Sequence[int]) -> str:
    """``"seeds 0–9: held-out reporting seeds; gains tuned on seeds 100–104"`` (or a warning if
    ``seeds`` include tuning seeds)."""
    span = f"seed {seeds[0]}" if len(seeds) == 1 else f"seeds {seeds[0]}–{seeds[-1]}"
    kind = "INCLUDES TUNING SEEDS" if set(seeds) & set(TUNING_SEEDS) else "held-out reporting seeds"
    return f"{span}: {kind}; gains tuned on seeds {TUNING_SEEDS_TEXT}"


class Progress:
    """One self-overwriting progress line on stderr: a bar, done/total, rate and ETA."""

    def __init__(self, total: int, what: str = "flights") -> None:
        self.total = total
        self.what = what
        self.t0 = time.perf_counter()

    def update(self, done: int) -> None:
        el = time.perf_counter() - self.t0
        rate = done / el if el > 0 else math.inf
        eta = (self.total - done) / rate if done and rate > 0 else math.nan
        bar = "#" * int(30 * done / max(self.total, 1))
        eta_s = "—" if math.isnan(eta) else f"{eta:.0f} s"
        line = f"[{bar:<30}] {done}/{self.total} {self.what}, {rate:.0f}/s, {el:.1f} s, ETA {eta_s}"
        print(f"\r{line}", end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        print(file=sys.stderr, flush=True)

    @property
    def elapsed_s(self) -> float:
        return time.perf_counter() - self.t0


FlightResult = Union[Metrics, FlightDivergedError]


def fly_all(scenarios: Sequence[dict[str, Any]], workers: int | None = None, what: str = "flights") -> list[FlightResult]:
    """Flies ``scenarios`` (:func:`indiquad.simulate` arguments) metrics-only through
    :func:`indiquad.simulate_many`, showing a :class:`Progress` line; each result is the
    flight's :class:`~indiquad.Metrics` or, for a flight that diverged, its
    :class:`~indiquad.errors.FlightDivergedError` (whose ``log["metrics"]`` covers the flight up
    to the stop). Any other error is raised."""
    results: list[FlightResult] = []
    prog = Progress(len(scenarios), what)
    chunk = max(8, 4 * (workers or os.cpu_count() or 1))
    try:
        for start in range(0, len(scenarios), chunk):
            for r in simulate_many(scenarios[start : start + chunk], workers=workers, metrics_only=True, return_exceptions=True):
                if isinstance(r, (FlightDivergedError, Metrics)):
                    results.append(r)
                else:
                    raise r
            prog.update(len(results))
    finally:
        prog.close()
    return results


def metrics_of(r: FlightResult) -> Metrics:
    """The metrics of a result of :func:`fly_all` (of the flight up to the stop if it diverged)."""
    if isinstance(r, Metrics):
        return r
    log = r.log
    m = log.get("metrics") if isinstance(log, dict) else None
    if isinstance(m, dict):
        return Metrics(**m)
    nan = math.nan
    return Metrics(nan, r.position_error_m if r.position_error_m is not None else nan, nan, nan, nan, nan, nan, nan)


def scenarios(args: argparse.Namespace) -> list[dict[str, Any]]:
    """The campaign's ``simulate`` arguments, one dict per run."""
    rng = np.random.default_rng(args.seed)
    base = Plant.default()
    traj = Lissajous(args.k, args.yaw_rate)
    out = []
    for i in range(args.runs):
        ang = rng.uniform(0, 2 * math.pi)
        wind = rng.uniform(0, args.wind)
        seed = args.seed * 100_003 + i
        mass = rng.uniform(1 - args.mass, 1 + args.mass)
        inertia = rng.uniform(1 - args.inertia, 1 + args.inertia, 3)
        k_tau = rng.uniform(1 - args.k_tau, 1 + args.k_tau, 4)
        wind_m_s = [wind * math.cos(ang), wind * math.sin(ang), 0.0]
        if getattr(args, "random_vehicle", False):
            # The simulator's own per-seed true vehicle (mass, inertia, k_τ, k_μz, J_rz, τ_m, CoM).
            plant = base.random_vehicle(seed).replace(wind_mean_m_s=wind_m_s)
        else:
            plant = base.replace(
                mass_factor=base.mass_factor * mass,
                inertia_factors=np.asarray(base.inertia_factors) * inertia,
                k_tau_factors=np.asarray(base.k_tau_factors) * k_tau,
                wind_mean_m_s=wind_m_s,
            )
        out.append(dict(trajectory=traj, plant=plant, seed=seed, duration_s=args.laps * 6 * math.pi / args.k))
    return out


def cmd_sweep(args: argparse.Namespace) -> int:
    # The CSV must be writable before any flight is flown.
    try:
        with open(args.csv, "a", newline=""):
            pass
    except OSError as e:
        print(f"indiquad sweep: error: argument --csv: cannot write {args.csv!r}: {e.strerror or e}", file=sys.stderr)
        return 2
    sc = scenarios(args)
    results: list[Any] = []
    t0 = time.perf_counter()
    chunk = max(1, min(16, args.runs // 20 or 1))
    prog = Progress(len(sc))
    for start in range(0, len(sc), chunk):
        results += simulate_many(sc[start : start + chunk], workers=args.workers, metrics_only=True, return_exceptions=True)
        prog.update(len(results))
    prog.close()
    rows = []
    for s, r in zip(sc, results):
        p: Plant = s["plant"]
        base = {
            "seed": s["seed"],
            "mass_factor": p.mass_factor,
            "inertia_x": p.inertia_factors[0],
            "k_tau_min": float(np.min(p.k_tau_factors)),
            "wind_m_s": float(np.linalg.norm(p.wind_mean_m_s)),
        }
        if isinstance(r, BaseException):
            rows.append({**base, "status": type(r).__name__, "reason": str(r), **{k: math.nan for k in _METRIC_KEYS}})
        else:
            rows.append({**base, "status": "ok", "reason": "", **dataclasses.asdict(r)})
    with open(args.csv, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    ok = [r for r in rows if r["status"] == "ok"]
    rms = np.array([r["rms_pos_err_m"] for r in ok]) * 100
    mx = np.array([r["max_pos_err_m"] for r in ok]) * 100
    table = [
        ["RMS ‖x − x_ref‖ [cm]", *_dist(rms)],
        ["max ‖x − x_ref‖ [cm]", *_dist(mx)],
    ]
    title = (
        f"Monte-Carlo sweep: {args.runs} flights of eq. (36), k = {args.k}, {args.laps:g} lap(s); mass ±{args.mass:.0%}, "
        f"inertia ±{args.inertia:.0%}, k_τ ±{args.k_tau:.0%} per motor, wind up to {args.wind:g} m/s"
    )
    print(render(["metric", "median", "p95", "worst"], table, title=title))
    failed = len(rows) - len(ok)
    print(f"\n{len(ok)} flew, {failed} failed (see 'status' and 'reason' in {args.csv}); {time.perf_counter() - t0:.1f} s wall")
    if failed:
        print("The statistics above cover the flights that finished only.")
        kinds: dict[str, int] = {}
        for r in rows:
            if r["status"] != "ok":
                kinds[str(r["status"])] = kinds.get(str(r["status"]), 0) + 1
        first = next(r for r in rows if r["status"] != "ok")
        print("failures: " + ", ".join(f"{k} × {n}" for k, n in kinds.items()) + f"; first (seed {first['seed']}): {first['reason']}")
    return 0 if failed == 0 else 1


_METRIC_KEYS = (
    "rms_pos_err_m",
    "max_pos_err_m",
    "rms_yaw_err_deg",
    "max_yaw_err_deg",
    "rms_speed_m_s",
    "max_speed_m_s",
    "rms_thrust_acc_m_s2",
    "max_thrust_acc_m_s2",
)


def _dist(x: np.ndarray) -> list[object]:
    if x.size == 0:
        return ["—", "—", "—"]
    return [float(np.median(x)), float(np.percentile(x, 95)), float(np.max(x))]


def build_args(argv: list[str]) -> argparse.Namespace:
    """The parsed ``indiquad sweep`` arguments for ``argv`` (for scripts and tests)."""
    p = argparse.ArgumentParser(prog="indiquad sweep")
    _add_arguments(p)
    return p.parse_args(argv)


def add_parser(sub: Any) -> None:
    """Registers ``indiquad sweep``."""
    s = sub.add_parser("sweep", help="Monte-Carlo campaign over seeds and plant perturbations")
    _add_arguments(s)
    s.set_defaults(func=cmd_sweep)


def _add_arguments(s: argparse.ArgumentParser) -> None:
    s.add_argument("--runs", type=positive_int, default=64, help="number of flights (default 64)")
    s.add_argument("--k", type=float, default=0.9, help="eq. (36) speed parameter (default 0.9)")
    s.add_argument("--yaw-rate", type=float, default=0.0, help="ψ̇ of eq. (36) [rad/s] (default 0)")
    s.add_argument("--laps", type=positive_float, default=1.0, help="laps of 6π/k s per flight (default 1)")
    s.add_argument("--mass", type=float, default=0.1, help="± relative mass error (default 0.1)")
    s.add_argument("--inertia", type=float, default=0.2, help="± relative inertia error per axis (default 0.2)")
    s.add_argument("--k-tau", type=float, default=0.05, help="± relative k_τ error per motor (default 0.05)")
    s.add_argument("--wind", type=float, default=3.0, help="largest mean wind speed [m/s] (default 3)")
    s.add_argument(
        "--random-vehicle",
        action="store_true",
        help="draw each run's true vehicle with Plant.random_vehicle(seed) (mass ±10 %%, inertia ±15 %%, "
        "k_τ ±5 %%, k_μz ±15 %%, J_rz ±30 %%, τ_m ±30 %%, CoM ±5 mm) instead of --mass/--inertia/--k-tau",
    )
    s.add_argument("--seed", type=int, default=0, help="seed of the campaign")
    s.add_argument("--workers", type=int, default=None, help="threads (default: one per CPU)")
    s.add_argument("--csv", default="sweep.csv", help="per-run table (default sweep.csv)")

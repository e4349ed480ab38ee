"""``indiquad sweep``: a Monte-Carlo campaign over seeds and plant perturbations.

Each run flies eq. (36) (one lap by default) in the realistic plant with a randomly perturbed
true vehicle and wind: mass ×U(1 − m, 1 + m), inertia per axis ×U(1 − i, 1 + i), k_τ per
motor ×U(1 − k, 1 + k), mean wind of random direction and speed U(0, w) m/s in the horizontal
plane, and a fresh sensor/gust seed. The perturbations are drawn from ``--seed`` with numpy, so
a campaign is reproducible. The flights run in parallel through
:func:`indiquad.simulate_many` (metrics only).

The CSV (``--csv``) has one row per run: its ``seed``, its whole random draw (every
:class:`~indiquad.Plant` field of :func:`draw_fields`, a vector one column per axis or motor,
e.g. ``inertia_factors_x``, ``k_tau_factors_1``, ``wind_mean_m_s_x``; with ``--random-vehicle``
also k_μz, J_rz, τ_m and the CoM offset), the wind speed ``wind_m_s``, ``status`` and ``reason``
(``ok`` or the error of a failed flight) and the metrics.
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

from ._argtypes import HelpFormatter, finite_float, fraction, nonnegative_float, nonnegative_int, positive_float, positive_int
from ._defaults import WHY, default, shown
from ._progress import Progress
from ._table import render
from . import _core
from .batch import simulate_many
from .errors import FlightDivergedError, IndiquadError
from . import paper
from ._model import Features, Quadrotor
from .controller import ControllerOptions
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


FlightResult = Union[Metrics, Exception]


def fly_all(scenarios: Sequence[dict[str, Any]], workers: int | None = None, what: str = "flights",
            keep: tuple[type[Exception], ...] = (FlightDivergedError,)) -> list[FlightResult]:
    """Flies ``scenarios`` (:func:`indiquad.simulate` arguments) metrics-only through
    :func:`indiquad.simulate_many`, showing the :class:`~indiquad._progress.Progress` line;
    each result is the flight's :class:`~indiquad.Metrics` or, for a flight that raised one of
    ``keep`` (by default: it diverged), the exception (a
    :class:`~indiquad.errors.FlightDivergedError`'s ``log["metrics"]`` covers the flight up
    to the stop). Any other error is raised."""
    results: list[FlightResult] = []
    chunk = max(8, 4 * (workers or os.cpu_count() or 1))
    with Progress(len(scenarios), what) as prog:
        for start in range(0, len(scenarios), chunk):
            for r in simulate_many(scenarios[start : start + chunk], workers=workers, metrics_only=True, return_exceptions=True):
                if isinstance(r, Metrics) or isinstance(r, keep):  # noqa: SIM101 (mypy narrows this form only)
                    results.append(r)
                else:
                    raise r
            prog.update(len(results))
    return results


def failure_counts(results: Sequence[FlightResult]) -> dict[str, int]:
    """How many of ``results`` failed, per kind: ``{"diverged": 2, "InfeasibleTrajectoryError": 1}``."""
    kinds: dict[str, int] = {}
    for r in results:
        if not isinstance(r, Metrics):
            kind = "diverged" if isinstance(r, FlightDivergedError) else type(r).__name__
            kinds[kind] = kinds.get(kind, 0) + 1
    return kinds


def metrics_of(r: FlightResult) -> Metrics:
    """The metrics of a result of :func:`fly_all` (of the flight up to the stop if it diverged;
    NaN for a flight that was not flown)."""
    if isinstance(r, Metrics):
        return r
    nan = math.nan
    if not isinstance(r, FlightDivergedError):
        return Metrics(nan, nan, nan, nan, nan, nan, nan, nan)
    log = r.log
    m = log.get("metrics") if isinstance(log, dict) else None
    if isinstance(m, dict):
        return Metrics(**m)
    return Metrics(nan, r.position_error_m if r.position_error_m is not None else nan, nan, nan, nan, nan, nan, nan)


def pm(mean: float, sd: float) -> str:
    """``mean ± sd`` with the precision of the table renderer."""
    if abs(mean) < 1e-2 and mean != 0.0:
        return f"{mean:.3g} ± {sd:.2g}"
    return f"{mean:.2f} ± {sd:.2f}"


# --- Campaigns shared by the commands and by indiquad.results (the README's tables) ----------

#: Hover after a maneuver's end, flown too so that the recovery is measured [s].
SETTLE_S = 1.0


def table2_scenarios(seeds: Sequence[int], *, plant: Plant, quad: Quadrotor | None = None, rate_hz: float = 500.0,
                     attitude: str = "quaternion", laps: float = 1.0, adaptive: bool = False) -> list[dict[str, Any]]:
    """The flights of ``indiquad table2``: every Table II column (eq. (36), ``laps`` laps of
    6π/k s) for each of ``seeds``, column by column; ``adaptive`` switches adaptive INDI on
    (``ControllerOptions.adapt_effectiveness``)."""
    opts = ControllerOptions(attitude=attitude, adapt_effectiveness=adaptive)
    return [dict(trajectory=Lissajous(c.k_rad_s, c.yaw_rate_rad_s), quad=quad, plant=plant, seed=s,
                 duration_s=laps * 6.0 * math.pi / c.k_rad_s, rate_hz=rate_hz, controller_options=opts)
            for c in paper.TABLE_II for s in seeds]


def finished_values(results: Sequence[FlightResult], key: str, scale: float = 1.0) -> np.ndarray:
    """``key`` of the :class:`~indiquad.Metrics` of the flights of ``results`` that finished, × ``scale``."""
    return np.array([getattr(r, key) * scale for r in results if isinstance(r, Metrics)])


#: The variants of ``indiquad ablation``: a name and the :class:`~indiquad.Features` flown.
ABLATIONS: tuple[tuple[str, Features], ...] = (
    ("full controller", Features()),
    ("linear INDI off (model thrust)", Features(linear_indi=False)),
    ("angular INDI off (model moment)", Features(angular_indi=False)),
    ("snap feed-forward off", Features(snap_feedforward=False)),
    ("jerk + snap feed-forward off", Features(jerk_feedforward=False, snap_feedforward=False)),
    ("linearised inversion (no Newton)", Features(newton_inversion=False)),
    ("feed-forward without f̂_ext", Features(flatness_with_f_ext=False)),
    ("no saturation priority", Features(saturation_priority=False)),
    ("thrust direction from the model τ_f (eq. 20 as printed)", Features(measured_thrust_direction=False)),
    ("rate feedback on the filtered gyro Ω_f (eq. 28 as printed)", Features(unfiltered_rate_feedback=False)),
)


def ablation_cases(base: Plant) -> list[tuple[str, float, float, Plant]]:
    """The flights of each ablation variant: label, k [rad/s], ψ̇ [rad/s] and plant (``base``,
    or ``base`` in 3.6 m/s mean wind with 1 m/s gusts)."""
    windy = base.replace(wind_mean_m_s=[3.0, -2.0, 0.0], gust_sigma_m_s=[1.0, 1.0, 0.5])
    return [("k=1.125", 1.125, 0.0, base), ("k=0.9, ψ̇=π", 0.9, math.pi, base), ("k=0.9, wind 3.6 m/s + gusts", 0.9, 0.0, windy)]


def ablation_cell(res: Sequence[FlightResult], key: str, scale: float) -> tuple[object, int]:
    """Mean of ``key`` over the flights of ``res`` that finished, marked with how many did not;
    returns the cell and the number of flights that did not finish."""
    ok = [r for r in res if isinstance(r, Metrics)]
    bad = len(res) - len(ok)
    if not ok:
        return f"diverged ({bad}/{len(res)})", bad
    v = float(np.mean([getattr(m, key) for m in ok])) * scale
    return (v if not bad else f"{v:.2f} ({bad}/{len(res)} div.)"), bad


@dataclasses.dataclass(frozen=True)
class Ablation:
    """The ablation's table: per variant its name and cells (mean RMS position error [cm] per
    case, then the first case's yaw RMS [deg]; a string for a cell with failed flights), and
    one line per (variant, case) with failed flights; ``results`` are all the flights."""

    cases: list[str]
    rows: list[list[object]]
    failures: list[str]
    results: list[FlightResult]


def ablation(variants: Sequence[tuple[str, Features]], base: Plant, seeds: int, workers: int | None = None) -> Ablation:
    """Flies every variant on every case of :func:`ablation_cases` for the seeds 0 … ``seeds`` − 1
    (a diverged or refused flight is kept and counted, not dropped)."""
    cases = ablation_cases(base)
    scen = [dict(trajectory=Lissajous(k, yr), plant=plant, seed=s, duration_s=6.0 * math.pi / k, features=feat)
            for _, feat in variants for _, k, yr, plant in cases for s in range(seeds)]
    results = fly_all(scen, workers=workers, what="ablation flights", keep=(IndiquadError,))
    rows: list[list[object]] = []
    failures: list[str] = []
    for v, (name, _) in enumerate(variants):
        row: list[object] = [name]
        for ci, (label, *_) in enumerate(cases):
            res = results[(v * len(cases) + ci) * seeds:][:seeds]
            cell, bad = ablation_cell(res, "rms_pos_err_m", 100.0)
            row.append(cell)
            if bad:
                kinds = failure_counts(res)
                failures.append(f"{name}, {label}: " + ", ".join(f"{n}/{seeds} {k}" for k, n in kinds.items())
                                + f" (first: {next(r for r in res if not isinstance(r, Metrics))})")
        row.append(ablation_cell(results[v * len(cases) * seeds:][:seeds], "rms_yaw_err_deg", 1.0)[0])
        rows.append(row)
    return Ablation([c[0] for c in cases], rows, failures, results)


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


#: The :class:`~indiquad.Plant` fields each run of ``--mass/--inertia/--k-tau`` draws (and the wind).
PERTURBED_FIELDS = ("mass_factor", "inertia_factors", "k_tau_factors", "wind_mean_m_s")


def draw_fields(random_vehicle: bool = False) -> tuple[str, ...]:
    """The :class:`~indiquad.Plant` fields a run of the campaign draws at random: the vehicle
    (``--mass/--inertia/--k-tau``, or every field of :meth:`~indiquad.Plant.random_vehicle` with
    ``--random-vehicle``) and the mean wind. The sensor and gust noise is drawn from the run's
    ``seed``."""
    if not random_vehicle:
        return PERTURBED_FIELDS
    return (*_core.random_perturbation(0), "wind_mean_m_s")


def _suffixes(n: int) -> tuple[str, ...]:
    # Vectors of 3 are per axis (x, y, z); of 4, per motor in eq. (6) order (1-4).
    return ("x", "y", "z") if n == 3 else tuple(str(i + 1) for i in range(n))


def draw_columns(plant: Plant, fields: Sequence[str]) -> dict[str, float]:
    """The CSV columns of a run's draw: each field of ``plant`` in ``fields``, a vector as one
    column per element (``inertia_factors_x``, ``k_tau_factors_1``, …)."""
    out: dict[str, float] = {}
    for name in fields:
        v = np.asarray(getattr(plant, name), dtype=float)
        if v.ndim == 0:
            out[name] = float(v)
        else:
            out.update({f"{name}_{sfx}": float(x) for sfx, x in zip(_suffixes(v.size), v)})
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
    t0 = time.perf_counter()
    results = fly_all(sc, workers=args.workers, keep=(Exception,))
    fields = draw_fields(args.random_vehicle)
    rows = []
    for s, r in zip(sc, results):
        p: Plant = s["plant"]
        base = {"seed": s["seed"], **draw_columns(p, fields), "wind_m_s": float(np.linalg.norm(p.wind_mean_m_s))}
        if isinstance(r, Metrics):
            rows.append({**base, "status": "ok", "reason": "", **dataclasses.asdict(r)})
        else:
            rows.append({**base, "status": type(r).__name__, "reason": str(r), **{k: math.nan for k in _METRIC_KEYS}})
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
    failed = len(rows) - len(ok)
    vehicle = ("true vehicle Plant.random_vehicle(seed)" if args.random_vehicle else
               f"mass ±{args.mass:.0%}, inertia ±{args.inertia:.0%}, k_τ ±{args.k_tau:.0%} per motor")
    title = (
        f"Monte-Carlo sweep: {args.runs} flights of eq. (36), k = {args.k:g}, {args.laps:g} lap(s); {vehicle}, "
        f"wind up to {args.wind:g} m/s" + (f"; statistics over the {len(ok)} flights that finished, {failed} failed" if failed else "")
    )
    print(render(["metric", "median", "p95", "worst"], table, title=title))
    print(f"\n{len(ok)} flew, {failed} failed (see 'status' and 'reason' in {args.csv}); {time.perf_counter() - t0:.1f} s wall")
    if failed:
        print(f"The statistics above cover the {len(ok)} flights that finished only.")
        kinds: dict[str, int] = {}
        for row in rows:
            if row["status"] != "ok":
                kinds[str(row["status"])] = kinds.get(str(row["status"]), 0) + 1
        first = next(row for row in rows if row["status"] != "ok")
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


WHY_K = WHY[("sweep", "--k")]


def build_args(argv: list[str]) -> argparse.Namespace:
    """The parsed ``indiquad sweep`` arguments for ``argv`` (for scripts and tests)."""
    p = argparse.ArgumentParser(prog="indiquad sweep", formatter_class=HelpFormatter)
    _add_arguments(p)
    return p.parse_args(argv)


def add_parser(sub: Any) -> None:
    """Registers ``indiquad sweep``."""
    s = sub.add_parser("sweep", help="Monte-Carlo campaign over seeds and plant perturbations",
                       description="Flies eq. (36) --runs times, each with a randomly perturbed true vehicle, a random mean "
                       "wind and its own sensor/gust seed, and prints the median, p95 and worst error; every run, its full "
                       f"random draw and its outcome go to --csv. k defaults to {shown('sweep', '--k')} here, against "
                       f"{shown('fly', '--k')} for `indiquad fly`: {WHY_K}.", formatter_class=HelpFormatter)
    _add_arguments(s)
    s.set_defaults(func=cmd_sweep)


def _add_arguments(s: argparse.ArgumentParser) -> None:
    def d(flag: str) -> Any:
        return default("sweep", flag)

    s.add_argument("--runs", type=positive_int, default=d("--runs"), help="number of flights (default %(default)s)")
    s.add_argument("--k", type=positive_float, default=d("--k"), help="eq. (36) speed parameter k [rad/s] (default %(default)g)")
    s.add_argument("--yaw-rate", type=finite_float, default=d("--yaw-rate"), help="ψ̇ of eq. (36) [rad/s] (default %(default)g)")
    s.add_argument("--laps", type=positive_float, default=d("--laps"), help="laps of 6π/k s per flight (default %(default)g)")
    s.add_argument("--mass", type=fraction, default=d("--mass"), help="± relative mass error (default %(default)g = ±10 %%)")
    s.add_argument("--inertia", type=fraction, default=d("--inertia"), help="± relative inertia error per axis (default %(default)g)")
    s.add_argument("--k-tau", type=fraction, default=d("--k-tau"), help="± relative k_τ (thrust coefficient) error per motor (default %(default)g)")
    s.add_argument("--wind", type=nonnegative_float, default=d("--wind"), help="largest mean wind speed [m/s] (default %(default)g)")
    s.add_argument(
        "--random-vehicle",
        action="store_true",
        help="draw each run's true vehicle with Plant.random_vehicle(seed) (mass ±10 %%, inertia ±15 %%, "
        "k_τ ±5 %%, k_μz ±15 %%, J_rz ±30 %%, τ_m ±30 %%, CoM ±5 mm) instead of --mass/--inertia/--k-tau",
    )
    s.add_argument("--seed", type=nonnegative_int, default=d("--seed"), help="seed of the campaign's random draws (default %(default)s)")
    s.add_argument("--workers", type=positive_int, default=None, help="threads (default: one per CPU)")
    s.add_argument("--csv", default=d("--csv"), help="per-run table: the run's seed, random draw, status and metrics (default %(default)s)")

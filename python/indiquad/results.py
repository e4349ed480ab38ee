"""The README's results tables, from one file: ``docs/results.json``.

``indiquad results [--only NAME ...]`` re-flies the selected tables (default: all), stores their
figures in the results file (keeping the other tables' entries) and rewrites every marked region
of the README from the file. A region is the text between ``<!-- results:NAME -->`` and
``<!-- /results:NAME -->``; :data:`REGIONS` says which table and which renderer produce it.
Improving a figure therefore means: ``indiquad results --only TABLE``, then committing
``docs/results.json`` together with the README (``tests/test_readme_figures.py`` checks that every
region is the rendering of the file, and re-flies every figure against it).

The file (JSON, sorted keys, two-space indent, figures rounded to :data:`DECIMALS` decimals)::

    {"schema_version": 1,
     "tables": {NAME: {"command": the equivalent CLI command,
                       "indiquad_version": the version that flew it,
                       "setup": what was flown (seeds, plant, vehicle, rate, attitude law, ...),
                       "data": the figures, in the table's own shape}}}

Figures are in the units the README prints (cm, deg, m/s, m/s²); the ``setup`` is in SI units.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import json
import math
import pathlib
import re
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import faults as F
from . import paper
from . import sensitivity as S
from ._argtypes import RawDescriptionHelpFormatter
from ._model import STANDARD_GRAVITY_M_S2, Features, Gains, Quadrotor
from ._progress import Progress
from .controller import ControllerOptions
from .simulation import Plant
from .sweep import ABLATIONS, SETTLE_S, FlightResult, ablation, finished_values, fly_all, pm, table2_scenarios
from .trajectories import MANEUVERS, Hover, Lissajous, race

#: Version of the file's layout; a reader refuses any other.
SCHEMA_VERSION = 1
#: Decimals kept of every figure in the file: the README prints two (three for the paired
#: differences); six keep a rendered figure equal to the directly rounded one (at four, Table
#: II's max error at ψ̇ = π/2, 1.884997 cm, was stored as 1.885 and printed as 1.89).
DECIMALS = 6
#: The results file and the README, relative to the working directory (the repository root).
DEFAULT_FILE = "docs/results.json"
DEFAULT_README = "README.md"

#: The held-out reporting seeds of the Table II style tables.
SEEDS_0_9 = list(range(10))

Data = dict[str, Any]


def _r(x: float | None) -> float | None:
    """``x`` rounded to :data:`DECIMALS` (``None`` for NaN, which JSON cannot hold)."""
    if x is None or not math.isfinite(x):
        return None
    return round(float(x), DECIMALS) + 0.0


def _stat(values: Sequence[float] | np.ndarray) -> dict[str, Any]:
    """Mean and sample sd (``ddof=1``) of ``values``, and how many there were."""
    v = np.asarray(values, dtype=float)
    mean = float(np.mean(v)) if v.size else math.nan
    sd = float(np.std(v, ddof=1)) if v.size > 1 else math.nan
    return {"mean": _r(mean), "sd": _r(sd), "n": int(v.size)}


def _cell_value(x: object) -> object:
    """A table cell for the file: a float rounded, anything else (a marker string) as is."""
    return _r(x) if isinstance(x, float) else x


def _num(x: object) -> str:
    """A README figure: two decimals for a number, the string itself otherwise."""
    return f"{x:.2f}" if isinstance(x, (int, float)) else str(x)


def _pm(s: dict[str, Any]) -> str:
    return pm(s["mean"], s["sd"])


def _row(cells: Sequence[object]) -> str:
    """A markdown table row (an empty cell as ``| |``)."""
    return "|" + "|".join(f" {c} " if str(c) else " " for c in cells) + "|"


def _table(headers: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A markdown table (the README's style: no alignment marks)."""
    return "\n".join([_row(headers), "|" + "---|" * len(headers), *(_row(r) for r in rows)])


def _md(label: str) -> str:
    """A label in a markdown cell (``|`` escaped)."""
    return label.replace("|", "\\|")


def _short(c: paper.Table2Column) -> str:
    """``k=0.9`` for ψ̇ = 0, else the column's label."""
    return c.label.removesuffix(", ψ̇=0")


def _paper_figure(v: float) -> str:
    """A Table II figure as the paper prints it (two significant figures)."""
    return f"{v:.1f}" if v < 10 else f"{v:.0f}"


def _signed(x: float, decimals: int) -> str:
    return f"{x:+.{decimals}f}".replace("-", "−")


# --- Table II: both attitude laws, the ideal plant, vehicles and rates ----------------------


def _metrics(res: Sequence[FlightResult], rows: Sequence[str] | None = None) -> Data:
    """Mean ± sd over the flights of ``res`` that finished of each Table II row (``rows``, by
    default all), keyed by its :class:`~indiquad.paper.Table2Column` field, the printed unit
    (``rms_pos_err_cm``, ``max_speed_m_s``, ...)."""
    return {pkey: _stat(finished_values(res, key, scale)) for _, key, pkey, scale in paper.ROWS if rows is None or pkey in rows}


def _diverged(res: Sequence[FlightResult]) -> int:
    """How many of ``res`` did not finish."""
    return len(res) - len(finished_values(res, "rms_pos_err_m"))


def _fly_table2(seeds: Sequence[int], plant: Plant, what: str, **kw: Any) -> list[Data]:
    """One entry per Table II column: every row's mean ± sd over the flights that finished,
    the per-seed RMS position error [cm] (``None`` where a flight diverged) and the count."""
    res = fly_all(table2_scenarios(seeds, plant=plant, **kw), what=what)
    n = len(seeds)
    out = []
    for i, c in enumerate(paper.TABLE_II):
        col: list[FlightResult] = res[i * n:(i + 1) * n]
        out.append({
            "column": c.label,
            "k_rad_s": c.k_rad_s,
            "yaw_rate_rad_s": _r(c.yaw_rate_rad_s),
            "flights": n,
            "diverged": _diverged(col),
            "metrics": _metrics(col),
            "rms_pos_err_cm_per_seed": [_r(getattr(r, "rms_pos_err_m", math.nan) * 100.0) for r in col],
            "rms_yaw_err_deg_per_seed": [_r(getattr(r, "rms_yaw_err_deg", math.nan)) for r in col],
        })
    return out


def _paired(a: Data, b: Data, key: str = "rms_pos_err_cm_per_seed") -> Data:
    """The paired difference a − b of two laws' per-seed figures ``key`` (RMS position [cm] by
    default) in one column: mean, sd and on how many seeds a was lower."""
    delta = np.array(a[key], dtype=float) - np.array(b[key], dtype=float)
    return {**_stat(delta), "lower": int(np.sum(delta < 0))}


def compute_table2() -> Data:
    plant = Plant.default()
    laws = {law: _fly_table2(SEEDS_0_9, plant, f"Table II flights, {law} law", attitude=law) for law in ("quaternion", "euler")}
    return {"command": "indiquad table2 --seeds 10 [--attitude euler]",
            "setup": {"seeds": SEEDS_0_9, "plant": "realistic", "vehicle": "default", "rate_hz": 500.0, "laps": 1.0,
                      "attitude": ["quaternion", "euler"]},
            "data": {**laws, "quaternion_minus_euler": [_paired(q, e) for q, e in zip(laws["quaternion"], laws["euler"])]}}


def render_table2(t: Data) -> str:
    """README "Results: Table II reproduced": every row, paper beside mean ± sd, quaternion law."""
    cols = t["data"]["quaternion"]
    headers = ["Table II row"] + [h for c in paper.TABLE_II for h in (f"{c.label} paper", "sim")]
    rows = []
    for i, (label, _, pkey, _) in enumerate(paper.ROWS):
        cells = [_pm(col["metrics"][pkey]) for col in cols]
        rows.append([_md(label)] + [x for c, cell in zip(paper.TABLE_II, cells)
                                    for x in (_paper_figure(getattr(c, pkey)), f"**{cell}**" if i == 0 else cell)])
    rows.append(["diverged flights"] + [x for col in cols for x in ("", f"{col['diverged']}/{col['flights']}")])
    return _table(headers, rows)


def render_attitude_laws(t: Data) -> str:
    """README: the two attitude laws' RMS position error and their paired difference."""
    d = t["data"]
    headers = [f"RMS ‖x − x_ref‖ [cm], seeds {t['setup']['seeds'][0]}–{t['setup']['seeds'][-1]}",
               *(_short(c) for c in paper.TABLE_II)]
    rows: list[list[object]] = [["Euler law (CDC)", *(_pm(c["metrics"]["rms_pos_err_cm"]) for c in d["euler"])],
                                ["quaternion law (TCST form, Hopf heading)", *(_pm(c["metrics"]["rms_pos_err_cm"]) for c in d["quaternion"])]]
    diffs = [f"{_signed(p['mean'], 3)} ± {p['sd']:.3f} ({p['lower']}/{p['n']}{' seeds better' if i == 0 else ''})"
             for i, p in enumerate(d["quaternion_minus_euler"])]
    rows.append(["paired difference, quaternion − Euler", *diffs])
    return _table(headers, rows)


#: The held-out seeds of adaptive INDI's Table II comparison (its settings were chosen on 0–2).
ADAPTIVE_TABLE2_SEEDS = list(range(10, 30))


def compute_adaptive_table2() -> Data:
    plant = Plant.default()
    s = ADAPTIVE_TABLE2_SEEDS
    runs = {name: _fly_table2(s, plant, f"Table II flights, {name}", adaptive=name == "adaptive") for name in ("fixed", "adaptive")}
    return {"command": f"indiquad table2 --seed-start {s[0]} --seeds {len(s)} [--adaptive]",
            "setup": {"seeds": s, "plant": "realistic", "vehicle": "default", "rate_hz": 500.0, "laps": 1.0, "attitude": "quaternion",
                      "compared": ["fixed", "adaptive"]},
            "data": {**runs,
                     "adaptive_minus_fixed": [_paired(a, f) for a, f in zip(runs["adaptive"], runs["fixed"])],
                     "adaptive_minus_fixed_yaw": [_paired(a, f, "rms_yaw_err_deg_per_seed") for a, f in zip(runs["adaptive"], runs["fixed"])]}}


def render_adaptive_table2(t: Data) -> str:
    """README "Default off": RMS position error [cm] of the fixed model and adaptive INDI per
    Table II column, and their paired difference."""
    d = t["data"]
    rows: list[list[object]] = [[label, *(_pm(c["metrics"]["rms_pos_err_cm"]) for c in d[key])]
                                for label, key in (("fixed model", "fixed"), ("adaptive", "adaptive"))]
    rows.append(["adaptive − fixed", *(f"{_signed(p['mean'], 2)} ± {p['sd']:.2f} ({p['lower']}/{p['n']}{' better' if i == 0 else ''})"
                                       for i, p in enumerate(d["adaptive_minus_fixed"]))])
    return _table(["", *(_short(c) for c in paper.TABLE_II)], rows)


def render_adaptive_yaw(t: Data) -> str:
    """README "Default off": the yaw RMS of both at the fastest yaw rate, inline."""
    d = t["data"]
    i = max(range(len(paper.TABLE_II)), key=lambda j: paper.TABLE_II[j].yaw_rate_rad_s)
    a, f, p = (d["adaptive"][i]["metrics"]["rms_yaw_err_deg"], d["fixed"][i]["metrics"]["rms_yaw_err_deg"], d["adaptive_minus_fixed_yaw"][i])
    return (f"RMS yaw at {_short(paper.TABLE_II[i])} {a['mean']:.2f} ± {a['sd']:.2f}° against {f['mean']:.2f} ± {f['sd']:.2f}°, "
            f"better on {p['lower']}/{p['n']} seeds; better in {sum(q['mean'] < 0 for q in d['adaptive_minus_fixed_yaw'])} of "
            f"{len(paper.TABLE_II)} columns on average")


def compute_table2_ideal() -> Data:
    plant = Plant.ideal()
    return {"command": "indiquad table2 --plant ideal --seeds 1 [--attitude euler]",
            "setup": {"seeds": [0], "plant": "ideal", "vehicle": "default", "rate_hz": 500.0, "laps": 1.0,
                      "attitude": ["quaternion", "euler"]},
            "data": {law: [c["metrics"]["rms_pos_err_cm"]["mean"] for c in _fly_table2([0], plant, f"ideal-plant flights, {law} law",
                                                                                       attitude=law)]
                     for law in ("quaternion", "euler")}}


def _ideal(law: str) -> Callable[[Data], str]:
    def render(t: Data) -> str:
        return " / ".join(f"{v:.2f}" for v in t["data"][law])

    render.__doc__ = f"README: the ideal plant's RMS position errors [cm], {law} law, inline."
    return render


#: The rows of the vehicle × rate table: vehicle preset and controller rate [Hz].
VEHICLE_RATES = (("default", 500.0), ("default", 2000.0), ("racer", 500.0), ("racer", 2000.0))


def compute_vehicle_rate() -> Data:
    plant = Plant.default()
    rows = []
    for vehicle, rate in VEHICLE_RATES:
        cols = _fly_table2(SEEDS_0_9, plant, f"Table II flights, {vehicle} at {rate:g} Hz", quad=Quadrotor.preset(vehicle), rate_hz=rate)
        rows.append({"vehicle": vehicle, "rate_hz": rate,
                     "columns": [{"column": c["column"], "diverged": c["diverged"], "rms_pos_err_cm": c["metrics"]["rms_pos_err_cm"]}
                                 for c in cols]})
    return {"command": "indiquad table2 --seeds 10 --vehicle VEHICLE --rate RATE",
            "setup": {"seeds": SEEDS_0_9, "plant": "realistic", "attitude": "quaternion", "laps": 1.0,
                      "vehicle_rate_hz": [list(v) for v in VEHICLE_RATES]},
            "data": rows}


def _rate_text(hz: float) -> str:
    return f"{hz / 1000:g} kHz" if hz >= 1000 else f"{hz:g} Hz"


def render_vehicle_rate(t: Data) -> str:
    """README "Racer at 2 kHz": RMS position error per vehicle and rate."""
    headers = ["vehicle, rate"] + [f"{_short(c)} ({'paper ' if i == 0 else ''}{c.rms_pos_err_cm:.1f})" for i, c in enumerate(paper.TABLE_II)]
    rows = [[f"{r['vehicle']}, {_rate_text(r['rate_hz'])}", *(_pm(c["rms_pos_err_cm"]) for c in r["columns"])] for r in t["data"]]
    return _table(headers, rows)


# --- The race and the maneuvers --------------------------------------------------------------

#: The race's rows: the Table II rows the README shows.
RACE_ROWS = ("rms_pos_err_cm", "max_pos_err_cm", "rms_yaw_err_deg", "max_speed_m_s", "max_thrust_acc_m_s2")
RACE_SPEED_M_S = 15.5
RACE_LAPS = 2


def compute_race() -> Data:
    q = Quadrotor.racer()
    tr = race(RACE_SPEED_M_S, RACE_LAPS, quad=q)
    res = fly_all([dict(trajectory=tr, quad=q, seed=s, duration_s=tr.lap_time_s, rate_hz=paper.TCST_CONTROL_RATE_HZ) for s in SEEDS_0_9],
                  what="race flights")
    return {"command": f"indiquad fly --vehicle racer --trajectory race --rate 2000 --speed {RACE_SPEED_M_S:g} --seed S",
            "setup": {"seeds": SEEDS_0_9, "plant": "realistic", "vehicle": "racer", "rate_hz": paper.TCST_CONTROL_RATE_HZ,
                      "speed_m_s": RACE_SPEED_M_S, "laps": RACE_LAPS, "attitude": "quaternion"},
            "data": {"diverged": _diverged(res), "metrics": _metrics(res, RACE_ROWS)}}


def render_race(t: Data) -> str:
    """README "The race": the racer's race against the TCST hardware figures."""
    g = STANDARD_GRAVITY_M_S2
    tcst = paper.TCST_3D
    headers = ["metric", f"TCST hardware ({tcst['max_speed_m_s']:g} m/s, {tcst['max_thrust_acc_m_s2'] / g:.1f} g)", "indiquad"]
    rows = []
    for label, _, pkey, _ in paper.ROWS:
        if pkey not in RACE_ROWS:
            continue
        s = t["data"]["metrics"][pkey]
        cell = _pm(s)
        if pkey == "rms_pos_err_cm":
            cell = f"**{cell}**"
        elif pkey == "max_thrust_acc_m_s2":
            cell += f" ({s['mean'] / g:.1f} g)"
        ref = tcst.get(pkey)
        rows.append([_md(label), "" if ref is None else f"{ref:g}", cell])
    return _table(headers, rows)


#: The variants of the race that the README states beside its table (the bullets under it):
#: name → what is flown instead of the race's default (seeds 0–9, RMS position error).
RACE_VARIANTS = ("euler", "snap-feedforward-off", "forward-yaw", "imu-2khz", "imu-2khz-designed")
#: The racer's hover at 2 kHz stated under the vehicle × rate table: seed and duration [s].
RACER_HOVER_SEED, RACER_HOVER_S = 0, 5.0


def _race_variants(q: Quadrotor) -> dict[str, dict[str, Any]]:
    """The :func:`indiquad.simulate` arguments (beside quad, seed, rate, duration) of every race
    variant of :data:`RACE_VARIANTS`, keyed by its name."""
    tr = race(RACE_SPEED_M_S, RACE_LAPS, quad=q)
    imu_2khz = Plant.default().replace(imu_rate_hz=2000.0)
    return {
        "euler": dict(trajectory=tr, controller_options=ControllerOptions(attitude="euler")),
        "snap-feedforward-off": dict(trajectory=tr, features=Features(snap_feedforward=False)),
        "forward-yaw": dict(trajectory=race(RACE_SPEED_M_S, RACE_LAPS, quad=q, yaw="forward")),
        "imu-2khz": dict(trajectory=tr, plant=imu_2khz),
        "imu-2khz-designed": dict(trajectory=tr, plant=imu_2khz,
                                  gains=Gains.from_poles(q, **Gains.design_poles(q, rate_hz=2000.0, imu_delay_s=0.002))),
    }


def compute_race_variants() -> Data:
    q = Quadrotor.racer()
    rate = paper.TCST_CONTROL_RATE_HZ
    data: Data = {}
    variants = _race_variants(q)
    assert tuple(variants) == RACE_VARIANTS
    for name in RACE_VARIANTS:
        v = variants[name]
        res = fly_all([dict(v, quad=q, seed=s, duration_s=v["trajectory"].lap_time_s, rate_hz=rate) for s in SEEDS_0_9],
                      what=f"race flights, {name}")
        data[name] = {"diverged": _diverged(res), "rms_pos_err_cm": _metrics(res, ("rms_pos_err_cm",))["rms_pos_err_cm"]}
    hover = fly_all([dict(trajectory=Hover(), quad=q, seed=RACER_HOVER_SEED, duration_s=RACER_HOVER_S, rate_hz=rate)],
                    what="racer hover")
    data["racer-hover"] = {"diverged": _diverged(hover), "rms_pos_err_cm": _metrics(hover, ("rms_pos_err_cm",))["rms_pos_err_cm"]}
    return {"command": "the race as in the race table with each variant's change (README \"The race\"); the hover: "
                       "indiquad.simulate(trajectories.Hover(), quad=Quadrotor.racer(), rate_hz=2000, duration_s=5, seed=0)",
            "setup": {"seeds": SEEDS_0_9, "plant": "realistic", "vehicle": "racer", "rate_hz": rate, "speed_m_s": RACE_SPEED_M_S,
                      "laps": RACE_LAPS, "variants": list(RACE_VARIANTS),
                      "racer_hover": {"seed": RACER_HOVER_SEED, "duration_s": RACER_HOVER_S}},
            "data": data}


#: Where the race's error comes from: each effect group of the realistic plant switched to its
#: ideal value on its own (name → the :class:`~indiquad.Plant` fields changed), then the ideal
#: plant; the race as in its table (quaternion law, seeds 0–9).
RACE_BREAKDOWN: dict[str, tuple[str, ...]] = {
    "drag": ("rotor_drag", "body_drag", "aero_moment"),
    "esc-battery": ("esc_mismatch", "battery_sag"),
    "wind": ("constant_wind", "gusts"),
    "latency": ("mocap_latency", "mocap_latency_jitter_s", "imu_delay_s", "encoder_delay_s", "actuator_delay_s"),
    "vibration": ("vibration_accel_m_s2", "vibration_gyro_rad_s"),
    "noise": ("sensor_noise", "sensor_biases"),
    "vehicle": ("mass_factor", "inertia_factors", "k_tau_factors", "k_mu_z_factors", "j_rz_factor", "motor_time_constant_factor",
                "com_offset_m"),
}
#: Groups whose effect the README states one by one; the others are bounded together.
RACE_BREAKDOWN_NAMED = ("drag", "esc-battery")
#: How the README names the other groups.
RACE_BREAKDOWN_LABELS = {"wind": "wind", "latency": "the latency and delays", "vibration": "vibration",
                         "noise": "sensor noise and biases", "vehicle": "the vehicle perturbation"}


def compute_race_breakdown() -> Data:
    from .simulation import simulate

    q = Quadrotor.racer()
    rate = paper.TCST_CONTROL_RATE_HZ
    tr = race(RACE_SPEED_M_S, RACE_LAPS, quad=q)
    real, ideal = Plant.default(), Plant.ideal()
    plants = {**{n: real.replace(**{f: getattr(ideal, f) for f in fs}) for n, fs in RACE_BREAKDOWN.items()}, "ideal": ideal}
    data: Data = {}

    def entry(res: Sequence[FlightResult]) -> Data:
        return {"diverged": _diverged(res), "rms_pos_err_cm": _metrics(res, ("rms_pos_err_cm",))["rms_pos_err_cm"]}

    # The realistic race, flown with its whole log (per axis, height) and its metrics from it.
    axes, height, metrics = [], [], []
    with Progress(len(SEEDS_0_9), "race flights, realistic, per axis") as prog:
        for s in SEEDS_0_9:
            f = simulate(tr, quad=q, seed=s, duration_s=tr.lap_time_s, rate_hz=rate)
            e = f.position_m - f.ref_position_m
            axes.append(np.sqrt(np.mean(e**2, axis=0)) * 100.0)
            height.append(float(np.max(-e[:, 2])) * 100.0)  # z down: above the reference is −e_z
            metrics.append(f.metrics)
            prog.advance()
    data["realistic"] = entry(metrics)
    for name, plant in plants.items():
        data[name] = entry(fly_all([dict(trajectory=tr, quad=q, plant=plant, seed=s, duration_s=tr.lap_time_s, rate_hz=rate)
                                    for s in SEEDS_0_9], what=f"race flights, {name}"))
    a = np.array(axes)
    data["per_axis_rms_cm"] = [_stat(a[:, i]) for i in range(3)]
    data["max_height_above_cm"] = _stat(height)
    return {"command": "the race as in the race table, in the realistic plant with one effect group at its ideal value, "
                       "and per axis (README \"The race\", \"Where the error comes from\")",
            "setup": {"seeds": SEEDS_0_9, "vehicle": "racer", "rate_hz": rate, "speed_m_s": RACE_SPEED_M_S, "laps": RACE_LAPS,
                      "attitude": "quaternion", "groups": {n: list(fs) for n, fs in RACE_BREAKDOWN.items()}},
            "data": data}


def render_race_breakdown(t: Data) -> str:
    """README "The race": the error per axis, in the ideal plant, and with each effect group off."""
    d = t["data"]
    x, y, z = (s["mean"] for s in d["per_axis_rms_cm"])
    mean = {n: d[n]["rms_pos_err_cm"]["mean"] for n in (*RACE_BREAKDOWN, "realistic", "ideal")}
    rest = [RACE_BREAKDOWN_LABELS[n] for n in RACE_BREAKDOWN if n not in RACE_BREAKDOWN_NAMED]
    bound = max(abs(mean[n] - mean["realistic"]) for n in RACE_BREAKDOWN if n not in RACE_BREAKDOWN_NAMED)
    return (f"per axis x {x:.2f}, y {y:.2f}, z {z:.2f} cm RMS, the height up to {d['max_height_above_cm']['mean']:.1f} cm above the "
            f"reference (means over the seeds); {mean['ideal']:.2f} cm in the ideal plant; without rotor and body drag "
            f"{mean['drag']:.2f} cm; without ESC mismatch and battery sag {mean['esc-battery']:.2f} cm; "
            f"{', '.join(rest[:-1])} and {rest[-1]} each change it by at most {bound:.2f} cm")


def _race_variant_cell(name: str) -> Callable[[Data], str]:
    def render(t: Data) -> str:
        s = t["data"][name]["rms_pos_err_cm"]
        return f"{s['mean']:.2f}" if name == "racer-hover" else _pm(s)

    render.__doc__ = f"README: the race variant {name!r}, RMS position error [cm] (mean ± sd), inline."
    return render


def _repo_module(root: pathlib.Path, relpath: str) -> Any:
    """A module of the repository that is not part of the package (a script or example: the
    README's tables come from a checkout), loaded from ``root / relpath``."""
    path = root / relpath
    spec = importlib.util.spec_from_file_location(path.stem, path)
    if spec is None or spec.loader is None or not path.is_file():
        raise FileNotFoundError(f"{path}: not found (run indiquad results from the repository root)")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


#: The Table II rows of the maneuver table.
MANEUVER_ROWS = ("rms_pos_err_cm", "max_pos_err_cm", "rms_yaw_err_deg")
#: The README's name of each maneuver of :data:`indiquad.trajectories.MANEUVERS`.
MANEUVER_LABELS = {"loop": "loop", "roll": "barrel roll", "split-s": "split-S", "flip": "pitch flip", "flip-roll": "roll flip"}


def _maneuver_params(name: str, p: dict[str, Any]) -> str:
    extra = {"roll": f", v_f {p.get('forward_speed_m_s', 0):g} m/s",
             "split-s": f", v_f {p.get('forward_speed_m_s', 0):g} m/s, {p.get('lateral_offset_m', 0):g} m right, {p.get('drop_m', 0):g} m lower"}
    return f"r {p['radius_m']:g} m, Ω {p['rate_rad_s']:g} rad/s, ε {p['top_speedup']:g}{extra.get(name, '')}"


def compute_maneuvers(root: pathlib.Path) -> Data:
    """The maneuvers' envelope (``scripts/maneuvers_figure.py``'s ``envelope``) and their flights."""
    envelope = _repo_module(root, "scripts/maneuvers_figure.py").envelope
    plant = Plant.default()
    opts = ControllerOptions(attitude="quaternion")
    builds = {name: build() for name, build in MANEUVERS.items()}
    scen = [dict(trajectory=m, plant=plant, seed=s, duration_s=m.lap_time_s + SETTLE_S, controller_options=opts)
            for m in builds.values() for s in SEEDS_0_9]
    res = fly_all(scen, what="maneuver flights")
    n = len(SEEDS_0_9)
    rows = []
    for i, (name, m) in enumerate(builds.items()):
        flown = res[i * n:(i + 1) * n]
        speed, tilt, lo, hi = envelope(m)
        rows.append({"maneuver": name, "params": _maneuver_params(name, m.params), "lap_s": _r(m.lap_time_s),
                     "peak_speed_m_s": _r(speed), "peak_tilt_deg": _r(tilt), "thrust_acc_min_m_s2": _r(lo), "thrust_acc_max_m_s2": _r(hi),
                     "diverged": _diverged(flown), "metrics": _metrics(flown, MANEUVER_ROWS)})
    return {"command": "python scripts/maneuvers_figure.py (indiquad fly --trajectory NAME --seed S)",
            "setup": {"seeds": SEEDS_0_9, "plant": "realistic", "vehicle": "default", "rate_hz": 500.0, "attitude": "quaternion",
                      "settle_s": SETTLE_S},
            "data": rows}


#: The maneuvers whose RMS the README prints in bold (the issue's targets: loop, roll, split-S).
MANEUVER_TARGETS = ("loop", "roll", "split-s")


def render_maneuvers(t: Data) -> str:
    """README "The maneuvers": envelope of each reference and its tracking over the seeds."""
    headers = ["maneuver", "parameters", "lap [s]", "peak speed [m/s]", "peak tilt [deg]", "‖a − g i_z‖ [m/s²]", "RMS [cm]",
               "max [cm]", "yaw RMS [deg]", "diverged"]
    rows = []
    for r in t["data"]:
        m = r["metrics"]
        rms = _pm(m["rms_pos_err_cm"])
        rows.append([MANEUVER_LABELS[r["maneuver"]], r["params"], f"{r['lap_s']:.2f}", f"{r['peak_speed_m_s']:.2f}",
                     f"{r['peak_tilt_deg']:.1f}", f"{r['thrust_acc_min_m_s2']:.2f} – {r['thrust_acc_max_m_s2']:.2f}",
                     f"**{rms}**" if r["maneuver"] in MANEUVER_TARGETS else rms, _pm(m["max_pos_err_cm"]), _pm(m["rms_yaw_err_deg"]),
                     f"{r['diverged']}/{len(t['setup']['seeds'])}"])
    return _table(headers, rows)


# --- Ablation, faults, sensitivity ---------------------------------------------------------

ABLATION_SEEDS = 2
#: The README's longer names of some ablation variants (the others are the CLI's).
ABLATION_LABELS = {
    "linear INDI off (model thrust)": "linear INDI off (model-based thrust a_c − g i_z)",
    "angular INDI off (model moment)": "angular INDI off (model-based moment JΩ̇_c + Ω×JΩ)",
    "linearised inversion (no Newton)": "linearised inversion (one Newton step)",
    "feed-forward without f̂_ext": "feed-forward without f̂_ext (reference state without disturbance)",
}


def compute_ablation() -> Data:
    abl = ablation(ABLATIONS, Plant.default(), ABLATION_SEEDS)
    return {"command": f"indiquad ablation --seeds {ABLATION_SEEDS}",
            "setup": {"seeds": list(range(ABLATION_SEEDS)), "plant": "realistic", "attitude": "quaternion", "laps": 1.0, "cases": abl.cases},
            "data": [{"variant": row[0], "cells": [_cell_value(c) for c in row[1:]]} for row in abl.rows]}


def render_ablation(t: Data) -> str:
    """README "Ablation": RMS position error [cm] per case and the first case's yaw RMS [deg];
    the full controller's position cells in bold."""
    cases = t["setup"]["cases"]
    headers = ["variant", *cases, f"{cases[0]} yaw RMS [deg]"]
    rows = []
    for i, r in enumerate(t["data"]):
        cells = [_num(c) for c in r["cells"]]
        if i == 0:
            cells = [f"**{c}**" for c in cells[:-1]] + cells[-1:]
        rows.append([ABLATION_LABELS.get(r["variant"], r["variant"]), *cells])
    return _table(headers, rows)


def _fault_rows(faults: Sequence[F.Fault], seeds: int, seed_start: int, what: str) -> list[Data]:
    """Every fault flown with the three controllers; per controller the cells of ``indiquad
    faults`` (RMS [cm], max [cm], sat [%], in bound)."""
    with Progress(sum(f.change is not None for f in faults) * seeds * 3, what) as prog:
        rows = F.run(faults, seeds=seeds, progress=lambda done, _total, label: prog.update(done, label), seed_start=seed_start)
    return [{"fault": r.fault.name, **{k: [_cell_value(c) for c in F._cells(v)] for k, v in
                                        (("indi", r.full), ("adaptive", r.adaptive), ("baseline", r.base))}} for r in rows]


FAULT_SEEDS = 3


def compute_faults() -> Data:
    return {"command": f"indiquad faults --seeds {FAULT_SEEDS}",
            "setup": {"seeds": list(range(FAULT_SEEDS)), "plant": "realistic with the fault", "k_rad_s": F.K_RAD_S, "laps": 1.0},
            "data": _fault_rows(F.FAULTS, FAULT_SEEDS, 0, "fault flights")}


def render_faults(t: Data) -> str:
    """README "Faults": INDI and baseline RMS, max and in bound (the CLI's sat and adaptive
    columns are in the file, not in this table)."""
    headers = ["fault", "INDI RMS [cm]", "INDI max [cm]", "INDI in bound", "baseline RMS [cm]", "baseline max [cm]", "baseline in bound"]
    rows = [[r["fault"], *(_num(r[k][i]) for k in ("indi", "baseline") for i in (0, 1, 3))] for r in t["data"]]
    return _table(headers, rows)


#: The faults of the README's adaptive table, flown on the held-out seeds 10–19.
ADAPTIVE_FAULTS = (
    "none (realistic plant)", "propeller damage 30 % on motor 1 at t = 5 s", "propeller damage 50 % on motor 1 at t = 5 s",
    "motor time constant τ_m ×1.5", "rotor inertia J_rz ×3", "k_τ −15 % on motor 1", "mass +30 %", "mass −20 %", "inertia +30 %",
    "inertia −30 %", "IMU dropout 50 ms (at t = 5 s)", "far start (2 m, 60° yaw), 1.25 s blend",
)
ADAPTIVE_SEEDS = 10
ADAPTIVE_SEED_START = 10
#: An adaptive RMS at most this fraction of the fixed model's is printed in bold.
ADAPTIVE_BOLD_RATIO = 0.95


def compute_faults_adaptive() -> Data:
    by_name = {f.name: f for f in F.FAULTS}
    return {"command": f"indiquad faults --seeds {ADAPTIVE_SEEDS} --seed-start {ADAPTIVE_SEED_START}",
            "setup": {"seeds": list(range(ADAPTIVE_SEED_START, ADAPTIVE_SEED_START + ADAPTIVE_SEEDS)), "plant": "realistic with the fault",
                      "k_rad_s": F.K_RAD_S, "laps": 1.0, "faults": list(ADAPTIVE_FAULTS)},
            "data": _fault_rows([by_name[n] for n in ADAPTIVE_FAULTS], ADAPTIVE_SEEDS, ADAPTIVE_SEED_START, "adaptive fault flights")}


def render_faults_adaptive(t: Data) -> str:
    """README "The fault table with adaptive INDI": RMS / max [cm] per controller; an adaptive
    RMS at most :data:`ADAPTIVE_BOLD_RATIO` of the fixed model's in bold."""
    rows = []
    for r in t["data"]:
        ad = _num(r["adaptive"][0])
        if isinstance(r["adaptive"][0], float) and isinstance(r["indi"][0], float) and r["adaptive"][0] <= ADAPTIVE_BOLD_RATIO * r["indi"][0]:
            ad = f"**{ad}**"
        rows.append([r["fault"], f"{_num(r['indi'][0])} / {_num(r['indi'][1])}", f"{ad} / {_num(r['adaptive'][1])}",
                     f"{_num(r['baseline'][0])} / {_num(r['baseline'][1])}"])
    return _table(["fault", "INDI", "adaptive INDI", "baseline (INDI off)"], rows)


#: The README's sensitivity rows: per parameter of :data:`indiquad.sensitivity.SWEEPS`, its values
#: (a subset of ``indiquad sensitivity --columns all``'s six points) and the README's label.
SENSITIVITY_ROWS: dict[str, tuple[str, tuple[float, ...]]] = {
    "mocap_latency_ms": ("mocap latency [ms]", (0.0, 10.0, 20.0, 30.0, 40.0, 50.0)),
    "imu_delay_ms": ("IMU delay [ms]", (0.0, 3.6, 6.0)),
    "actuator_delay_ms": ("actuator delay [ms]", (0.0, 2.4, 4.0)),
    "vibration_factor": ("vibration [× default]", (0.0, 1.8, 3.0)),
    "motor_time_constant_factor": ("true τ_m / model", (0.6, 1.2, 1.6)),
    "mass_factor": ("true mass / model", (0.7, 0.82, 0.94, 1.06, 1.18, 1.3)),
}
SENSITIVITY_SEEDS = 3
SENSITIVITY_VARIANTS = ("on", "off")


def compute_sensitivity() -> Data:
    sweeps = {s.name: s for s in S.SWEEPS}
    seeds = list(range(SENSITIVITY_SEEDS))
    cfgs = [cfg for name, (_, values) in SENSITIVITY_ROWS.items() for v in values
            for cfg in S.configs([dataclasses.replace(sweeps[name], lo=v, hi=v, variants=SENSITIVITY_VARIANTS)], paper.TABLE_II, seeds, 1)]
    flights = S.run(cfgs)
    per_cell = len(seeds)
    rows = []
    i = 0
    for name, (_, values) in SENSITIVITY_ROWS.items():
        for v in values:
            cells = []
            for var in SENSITIVITY_VARIANTS:
                for c in paper.TABLE_II:
                    cl = S.cell(flights[i:i + per_cell])
                    i += per_cell
                    cells.append({"compensation": var, "column": c.label, "mean_rms_cm": _r(cl.mean_rms_cm),
                                  "worst_max_cm": _r(cl.worst_max_cm), "diverged": cl.diverged, "flights": cl.flights})
            rows.append({"parameter": name, "value": v, "cells": cells})
    return {"command": "indiquad sensitivity --columns all --points 6 (the README's rows)",
            "setup": {"seeds": seeds, "plant": "realistic with one parameter changed", "attitude": "quaternion", "laps": 1.0,
                      "compensation": list(SENSITIVITY_VARIANTS)},
            "data": rows}


def _sensitivity_cell(d: Data) -> str:
    nan = math.nan
    return S.Cell(nan if d["mean_rms_cm"] is None else d["mean_rms_cm"], nan if d["worst_max_cm"] is None else d["worst_max_cm"],
                  d["diverged"], d["flights"]).markdown()


def render_sensitivity(t: Data) -> str:
    """README "Hardware timing": mean RMS [cm] per parameter value, column and compensation."""
    headers = ["parameter", "value"] + [f"{_short(c)} on" if var == "on" else var for c in paper.TABLE_II for var in SENSITIVITY_VARIANTS]
    rows = []
    for r in t["data"]:
        by = {(d["column"], d["compensation"]): d for d in r["cells"]}
        rows.append([SENSITIVITY_ROWS[r["parameter"]][0], f"{r['value']:g}",
                     *(_sensitivity_cell(by[(c.label, var)]) for c in paper.TABLE_II for var in SENSITIVITY_VARIANTS)])
    return _table(headers, rows)


# --- RotorPy ---------------------------------------------------------------------------------

ROTORPY_VEHICLES = ("px4_sihsim_quadx", "hummingbird")
#: ``examples/rotorpy_compare.py``'s defaults: eq. (36) at k = 0.7, r_xy 1.5 m, r_z 0.5 m, 8 s at 500 Hz, seed 0.
ROTORPY_SETUP: dict[str, Any] = {"k_rad_s": 0.7, "r_xy_m": 1.5, "r_z_m": 0.5, "t_final_s": 8.0, "rate_hz": 500.0, "seed": 0}


def compute_rotorpy(root: pathlib.Path) -> Data:
    """The RotorPy comparison, flown by ``examples/rotorpy_compare.py``'s ``fly`` (needs the
    ``rotorpy`` extra)."""
    import importlib

    from .integrations import rotorpy as irp

    se3_control = importlib.import_module("rotorpy.controllers.quadrotor_control").SE3Control

    fly = _repo_module(root, "examples/rotorpy_compare.py").fly
    s = ROTORPY_SETUP
    traj = irp.as_rotorpy_trajectory(Lissajous(k=s["k_rad_s"], r_xy=s["r_xy_m"], r_z=s["r_z_m"]))
    rows = []
    with Progress(2 * len(ROTORPY_VEHICLES), "RotorPy flights") as prog:
        for name in ROTORPY_VEHICLES:
            qp = importlib.import_module(f"rotorpy.vehicles.{name}_params").quad_params
            indi = fly(qp, irp.IndiController(qp, rate_hz=s["rate_hz"]), traj, s["t_final_s"], s["rate_hz"], s["seed"]) * 100.0
            prog.advance(note=f"{name}, indiquad")
            se3 = fly(qp, se3_control(qp), traj, s["t_final_s"], s["rate_hz"], s["seed"]) * 100.0
            prog.advance(note=f"{name}, SE3")
            rows.append({"vehicle": name, "mass_kg": float(qp["mass"]), "indiquad_rms_cm": _r(indi), "se3_rms_cm": _r(se3),
                         "ratio": _r(se3 / indi)})
    return {"command": "python examples/rotorpy_compare.py", "setup": dict(s, vehicles=list(ROTORPY_VEHICLES)), "data": rows}


def render_rotorpy(t: Data) -> str:
    """README "RotorPy": indiquad against RotorPy's SE3 controller in RotorPy."""
    rows = [[f"{r['vehicle']} ({r['mass_kg']:g} kg)", f"{r['indiquad_rms_cm']:.2f}", f"{r['se3_rms_cm']:.2f}", f"{r['ratio']:.1f}"]
            for r in t["data"]]
    return _table(["vehicle", "indiquad RMS [cm]", "RotorPy SE3 RMS [cm]", "SE3 / indiquad"], rows)


#: RotorPy's vehicles flown with the vehicle-aware default gains, and the eq. (36) speed factor
#: of each one's flight from rest (the crazyflie's thrust-to-weight is lower).
ROTORPY_DESIGN_VEHICLES: dict[str, float] = {"px4_sihsim_quadx": 0.7, "hummingbird": 0.7, "crazyflie": 0.5}
#: Both flights: RotorPy at 500 Hz, aerodynamics on, no wind, seed 0; the settling flight holds
#: the origin from a 0.2 m offset along x for 5 s; the flight from rest starts at eq. (36)'s
#: start point with zero velocity and the accelerometer assumed at rest, and is scored from 5 s on.
ROTORPY_DESIGN_SETUP: dict[str, Any] = {"rate_hz": 500.0, "seed": 0, "offset_m": 0.2, "settle_s": 5.0, "r_xy_m": 1.5, "r_z_m": 0.5,
                                        "rest_flight_s": 10.0, "score_from_s": 5.0}


def compute_rotorpy_design(_root: pathlib.Path) -> Data:
    """The vehicle-aware default gains on RotorPy's vehicles: the designed pole frequencies, the
    error left 5 s after a 0.2 m offset, and eq. (36) flown from rest (its RMS error from 5 s
    on, and whether a motor reached a bound then). Needs the ``rotorpy`` extra."""
    import importlib

    from .integrations import rotorpy as irp

    Environment = importlib.import_module("rotorpy.environments").Environment
    HoverTraj = importlib.import_module("rotorpy.trajectories.hover_traj").HoverTraj
    Multirotor = importlib.import_module("rotorpy.vehicles.multirotor").Multirotor

    s = ROTORPY_DESIGN_SETUP
    rate = s["rate_hz"]

    def flight(qp: Any, traj: Any, x0: dict[str, Any], t_final: float, **kw: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        vehicle = Multirotor(qp, initial_state=x0, control_abstraction="cmd_motor_speeds", aero=True)
        np.random.seed(s["seed"])
        env = Environment(vehicle=vehicle, controller=irp.IndiController(qp, rate_hz=rate, **kw), trajectory=traj, sim_rate=rate)
        r = env.run(t_final=t_final, terminate=False)
        if r["exit"].name != "TIMEOUT":
            raise RuntimeError(f"flight ended early: {r['exit'].value}")
        err = np.linalg.norm(r["state"]["x"] - r["flat"]["x"], axis=1)
        return np.asarray(r["time"]), err, np.asarray(r["control"]["saturated"])

    rows = []
    with Progress(2 * len(ROTORPY_DESIGN_VEHICLES), "RotorPy vehicle flights") as prog:
        for name, k in ROTORPY_DESIGN_VEHICLES.items():
            qp = importlib.import_module(f"rotorpy.vehicles.{name}_params").quad_params
            quad = irp.quadrotor_from_params(qp)[0]
            poles = Gains.design_poles(quad, rate_hz=rate)
            hover = HoverTraj(x0=np.zeros(3))
            x0 = irp.reference_initial_state(qp, hover.update(0.0))
            x0["x"] = x0["x"] + np.array([s["offset_m"], 0.0, 0.0])
            _, settle_err, _ = flight(qp, hover, x0, s["settle_s"])
            prog.advance(note=f"{name}, settling")
            traj = irp.as_rotorpy_trajectory(Lissajous(k=k, r_xy=s["r_xy_m"], r_z=s["r_z_m"]))
            x0 = irp.reference_initial_state(qp, traj.update(0.0))
            x0["v"] = np.zeros(3)
            t, err, sat = flight(qp, traj, x0, s["rest_flight_s"], first_accel="rest")
            prog.advance(note=f"{name}, eq. (36) from rest")
            late = t >= s["score_from_s"]
            rows.append({"vehicle": name, "tau_m_ms": _r(quad.motor_time_constant_s * 1e3), "k_rad_s": k,
                         "tilt_omega_rad_s": _r(poles["tilt_omega_rad_s"]), "position_omega_rad_s": _r(poles["position_omega_rad_s"]),
                         "settled_err_cm": _r(float(settle_err[-1]) * 100.0),
                         "rest_rms_cm": _r(float(np.sqrt(np.mean(err[late] ** 2))) * 100.0),
                         "rest_saturated_late": bool(sat[late].any()), "rest_saturated_any": bool(sat.any())})
    return {"command": "indiquad results --only rotorpy-design", "setup": dict(s, vehicles=dict(ROTORPY_DESIGN_VEHICLES)), "data": rows}


def _slash(t: Data, key: str, fmt: str) -> str:
    """``a / b / c``: ``key`` of every vehicle of the table, formatted with ``fmt``."""
    return " / ".join(format(r[key], fmt) for r in t["data"])


def render_rotorpy_design(t: Data) -> str:
    """README "Default gains": each RotorPy vehicle's τ_m and designed tilt / position frequency."""
    return ", ".join(f"{r['vehicle']} (τ_m {r['tau_m_ms']:g} ms) tilt {r['tilt_omega_rad_s']:.2f} / position {r['position_omega_rad_s']:.2f}"
                     for r in t["data"])


def render_rotorpy_rest(t: Data) -> str:
    """README "Default gains": eq. (36) from rest in RotorPy, its set-up, bounds and RMS."""
    s = t["setup"]
    late = [r["vehicle"] for r in t["data"] if r["rest_saturated_late"]]
    bound = ("no vehicle had a motor at a bound" if not late else f"{', '.join(late)} had a motor at a bound") + f" after {s['score_from_s']:g} s"
    return (f"(k = {', '.join(format(r['k_rad_s'], 'g') for r in t['data'])}; {s['rest_flight_s']:g} s; seed {s['seed']}), {bound}, "
            f"with RMS errors from {s['score_from_s']:g} s on of {_slash(t, 'rest_rms_cm', '.2f')} cm")


# --- The registry: tables, README regions --------------------------------------------------


@dataclass(frozen=True)
class Table:
    """One entry of the results file: ``compute(root)`` flies it (``root``: the repository)."""

    name: str
    help: str
    compute: Callable[[pathlib.Path], Data]
    #: The Python package it needs beyond indiquad's own (``None``: none).
    needs: str | None = None


@dataclass(frozen=True)
class Region:
    """One marked README region: rendered by ``render`` from the entry ``table``; ``inline``
    regions sit inside a line of text, the others are blocks of whole lines."""

    name: str
    table: str
    render: Callable[[Data], str]
    inline: bool = False


TABLES: dict[str, Table] = {t.name: t for t in (
    Table("table2", "Table II, both attitude laws, seeds 0–9", lambda _root: compute_table2()),
    Table("adaptive-table2", "Table II, fixed model against adaptive INDI, seeds 10–29", lambda _root: compute_adaptive_table2()),
    Table("table2-ideal", "Table II in the ideal plant, seed 0, both laws", lambda _root: compute_table2_ideal()),
    Table("vehicle-rate", "Table II RMS for {default, racer} × {500 Hz, 2 kHz}", lambda _root: compute_vehicle_rate()),
    Table("race", "the racer's race at 2 kHz", lambda _root: compute_race()),
    Table("race-variants", "the race's variants and the racer's hover at 2 kHz", lambda _root: compute_race_variants()),
    Table("race-breakdown", "the race per axis and with each plant effect group off", lambda _root: compute_race_breakdown()),
    Table("maneuvers", "the maneuvers through inverted flight", compute_maneuvers),
    Table("ablation", "the ablation, seeds 0–1", lambda _root: compute_ablation()),
    Table("faults", "the fault table, seeds 0–2", lambda _root: compute_faults()),
    Table("faults-adaptive", "the fault table with adaptive INDI, seeds 10–19", lambda _root: compute_faults_adaptive()),
    Table("sensitivity", "the hardware-timing sensitivity rows, seeds 0–2", lambda _root: compute_sensitivity()),
    Table("rotorpy", "indiquad against RotorPy's SE3 in RotorPy", compute_rotorpy, needs="rotorpy"),
    Table("rotorpy-design", "the default gains on RotorPy's vehicles: settling and eq. (36) from rest", compute_rotorpy_design,
          needs="rotorpy"),
)}

REGIONS: dict[str, Region] = {r.name: r for r in (
    Region("table2", "table2", render_table2),
    Region("attitude-laws", "table2", render_attitude_laws),
    Region("adaptive-table2", "adaptive-table2", render_adaptive_table2),
    Region("adaptive-yaw", "adaptive-table2", render_adaptive_yaw, inline=True),
    Region("ideal-quaternion", "table2-ideal", _ideal("quaternion"), inline=True),
    Region("ideal-euler", "table2-ideal", _ideal("euler"), inline=True),
    Region("vehicle-rate", "vehicle-rate", render_vehicle_rate),
    Region("race", "race", render_race),
    *(Region(f"race-{n}" if n != "racer-hover" else n, "race-variants", _race_variant_cell(n), inline=True)
      for n in (*RACE_VARIANTS, "racer-hover")),
    Region("race-breakdown", "race-breakdown", render_race_breakdown, inline=True),
    Region("maneuvers", "maneuvers", render_maneuvers),
    Region("ablation", "ablation", render_ablation),
    Region("faults", "faults", render_faults),
    Region("faults-adaptive", "faults-adaptive", render_faults_adaptive),
    Region("sensitivity", "sensitivity", render_sensitivity),
    Region("rotorpy", "rotorpy", render_rotorpy),
    Region("rotorpy-design", "rotorpy-design", render_rotorpy_design, inline=True),
    Region("rotorpy-settled", "rotorpy-design", lambda t: _slash(t, "settled_err_cm", ".3g") + " cm", inline=True),
    Region("rotorpy-rest", "rotorpy-design", render_rotorpy_rest, inline=True),
)}


# --- The file and the README ------------------------------------------------------------------


def load(path: str | pathlib.Path) -> Data:
    """The results file at ``path`` (an empty one if it does not exist); raises ``ValueError``
    for another schema version."""
    p = pathlib.Path(path)
    if not p.exists():
        return {"schema_version": SCHEMA_VERSION, "tables": {}}
    doc = json.loads(p.read_text(encoding="utf-8"))
    if doc.get("schema_version") != SCHEMA_VERSION:
        raise ValueError(f"{p}: schema_version {doc.get('schema_version')!r}, this indiquad reads {SCHEMA_VERSION}")
    return dict(doc)


def dumps(doc: Data) -> str:
    """The file's text: sorted keys, two-space indent, a final newline."""
    return json.dumps(doc, indent=2, sort_keys=True, ensure_ascii=False, allow_nan=False) + "\n"


def save(doc: Data, path: str | pathlib.Path) -> None:
    pathlib.Path(path).write_text(dumps(doc), encoding="utf-8")


_REGION = re.compile(r"(?P<open><!-- results:(?P<name>[\w-]+) -->)(?P<body>.*?)(?P<close><!-- /results:(?P=name) -->)", re.DOTALL)


def regions(text: str) -> dict[str, str]:
    """The marked regions of ``text``: name → the text between the markers."""
    return {m["name"]: m["body"] for m in _REGION.finditer(text)}


def _indent_of(text: str, pos: int) -> str:
    """The whitespace before ``pos`` on its line (the indent of a block region in a list item)."""
    start = text.rfind("\n", 0, pos) + 1
    prefix = text[start:pos]
    return prefix if not prefix.strip() else ""


def region_body(doc: Data, region: Region, indent: str = "") -> str:
    """What the README holds between ``region``'s markers, rendered from the file ``doc``."""
    entry = doc["tables"].get(region.table)
    if entry is None:
        raise KeyError(f"README region {region.name!r}: the results file has no table {region.table!r}")
    text = region.render(entry)
    if region.inline:
        return text
    return "\n" + "".join(f"{indent}{line}\n" for line in text.split("\n")) + indent


def render_readme(text: str, doc: Data) -> str:
    """``text`` with every marked region rendered from ``doc``; raises ``KeyError`` for a
    region :data:`REGIONS` does not know."""
    def sub(m: re.Match[str]) -> str:
        name = m["name"]
        if name not in REGIONS:
            raise KeyError(f"README region {name!r} is not one of {', '.join(REGIONS)}")
        return m["open"] + region_body(doc, REGIONS[name], _indent_of(text, m.start())) + m["close"]

    return _REGION.sub(sub, text)


def update(names: Sequence[str], file: pathlib.Path, root: pathlib.Path, version: str) -> Data:
    """Flies the tables ``names`` and stores them in the results file ``file`` (the other
    entries kept); returns the file's new content."""
    doc = load(file)
    for i, name in enumerate(names):
        t = TABLES[name]
        print(f"indiquad results: {name} ({i + 1}/{len(names)}): {t.help} ...", file=sys.stderr, flush=True)
        entry = t.compute(root)
        entry["indiquad_version"] = version
        doc["tables"][name] = entry
        save(doc, file)  # after each table, so an interrupted run keeps what was flown
    return doc


# --- Command line -----------------------------------------------------------------------------


def _table_name(text: str) -> str:
    if text not in TABLES:
        raise argparse.ArgumentTypeError(f"unknown table {text!r} (known: {', '.join(TABLES)})")
    return text


def _missing(module: str) -> bool:
    return importlib.util.find_spec(module) is None


def cmd_results(a: argparse.Namespace) -> int:
    """``indiquad results``: re-fly, store, render the README."""
    from . import __version__

    readme = pathlib.Path(a.readme if a.readme is not None else DEFAULT_README)
    if not readme.is_file():
        print(f"indiquad results: error: argument --readme: {str(readme)!r} is not a file", file=sys.stderr)
        return 2
    file = pathlib.Path(a.file) if a.file is not None else readme.parent / DEFAULT_FILE
    if not file.parent.is_dir():
        print(f"indiquad results: error: argument --file: directory {str(file.parent)!r} does not exist", file=sys.stderr)
        return 2
    try:
        load(file)
    except (ValueError, OSError) as e:
        print(f"indiquad results: error: argument --file: {e}", file=sys.stderr)
        return 2
    names = list(dict.fromkeys(a.only)) if a.only else list(TABLES)
    skipped = [n for n in names if TABLES[n].needs is not None and _missing(str(TABLES[n].needs))]
    if a.only and skipped:
        print(f"indiquad results: error: argument --only: {', '.join(skipped)} needs the {TABLES[skipped[0]].needs} package",
              file=sys.stderr)
        return 2
    for n in skipped:
        print(f"indiquad results: {n} skipped ({TABLES[n].needs} is not installed); its entry is kept", file=sys.stderr)
    try:
        doc = update([n for n in names if n not in skipped] if not a.no_fly else [], file, readme.parent, __version__)
        text = readme.read_text(encoding="utf-8")
        new = render_readme(text, doc)
    except (KeyError, FileNotFoundError) as e:
        # A region without its table in the file, or a repository script missing beside the README.
        print(f"indiquad results: error: {e.args[0] if e.args else e}", file=sys.stderr)
        return 2
    readme.write_text(new, encoding="utf-8")
    changed = sum(regions(text)[k] != v for k, v in regions(new).items())
    print(f"wrote {file} ({len(doc['tables'])} tables) and {readme} ({len(regions(new))} regions, {changed} changed)")
    return 0


_DESCRIPTION = """\
Re-flies the README's results tables, stores every figure in one results file (docs/results.json:
what was flown, the seeds, the indiquad version, the figures) and rewrites the README's marked
regions (<!-- results:NAME --> ... <!-- /results:NAME -->) from that file. Improving a figure means
running this and committing docs/results.json with the README; tests/test_readme_figures.py re-flies
every figure of the file and checks that the README is its rendering.

Tables (--only):
""" + "\n".join(f"  {t.name:<16} {t.help}" for t in TABLES.values())


def add_parser(sub: Any) -> None:
    """Registers ``indiquad results`` (called by :func:`indiquad.cli.build_parser`)."""
    r = sub.add_parser("results", help="re-fly the README's tables into docs/results.json and render them into the README",
                       description=_DESCRIPTION, formatter_class=RawDescriptionHelpFormatter)
    r.add_argument("--only", type=_table_name, nargs="+", metavar="NAME", default=None,
                   help=f"fly only these tables, keeping the others' entries (default: all; known: {', '.join(TABLES)})")
    r.add_argument("--file", default=None, help=f"the results file (default: {DEFAULT_FILE} beside the README)")
    r.add_argument("--readme", default=None, help=f"the README whose marked regions are rewritten (default: {DEFAULT_README})")
    r.add_argument("--no-fly", action="store_true", help="fly nothing: only render the README from the results file")
    r.set_defaults(func=cmd_results)

"""The README's figures, pinned: the simulator is deterministic, so each figure is re-flown and
must stay within 5 % of the value stored in ``docs/results.json`` (a 5 % regression fails; an
improvement also fails, and then the file and the README are regenerated together with
``indiquad results --only TABLE``). The README's result tables are the rendering of that file,
checked exactly by :func:`test_readme_regions_are_the_rendering_of_the_results_file`.

Every test here flies its table its own way (not through :mod:`indiquad.results`), so a change in
the CLI's flights shows up as a difference to the file.
"""

from __future__ import annotations

import math
import pathlib
from typing import Any

import numpy as np
import pytest

import indiquad as iq
from indiquad import paper, results
from indiquad.cli import SETTLE_S
from indiquad.trajectories import MANEUVERS, Lissajous, race

ROOT = pathlib.Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
RESULTS = results.load(ROOT / results.DEFAULT_FILE)
SEEDS = range(10)
REL = 0.05


def _table(name: str, seeds: range | None = None) -> Any:
    """The results file's figures of table ``name``, after checking that it was flown on ``seeds``."""
    entry = RESULTS["tables"][name]
    if seeds is not None:
        assert entry["setup"]["seeds"] == list(seeds), (name, entry["setup"]["seeds"])
    return entry["data"]


def _mean_rms_cm(scenarios: list[dict[str, object]]) -> float:
    res = iq.simulate_many(scenarios, metrics_only=True)
    return float(np.mean([r.rms_pos_err_m for r in res])) * 100.0


def _off_figures(scenarios: list[dict[str, object]], want: dict[str, Any], what: str) -> list[str]:
    """Flies ``scenarios`` and compares the mean over them of every Table II row that the results
    file's ``want`` (a table's ``metrics``: row → mean, sd) holds; returns the rows off by more
    than 5 %."""
    res = iq.simulate_many(scenarios, metrics_only=True)
    got = {pkey: float(np.mean([getattr(r, key) for r in res])) * scale for _, key, pkey, scale in paper.ROWS}
    assert set(want) <= set(got), (what, sorted(want))
    return [f"{what} {k}: {got[k]:.3f}, results file {s['mean']}" for k, s in want.items() if got[k] != pytest.approx(s["mean"], rel=REL)]


@pytest.mark.parametrize("law", ["euler", "quaternion"])
def test_table2_figures(law: str) -> None:
    """Table II, both attitude laws, seeds 0–9: the mean of every row of every column."""
    opts = iq.ControllerOptions(attitude=law)
    cols = _table("table2", SEEDS)[law]
    assert [c["column"] for c in cols] == [c.label for c in paper.TABLE_II]
    bad = []
    for col, c in zip(cols, paper.TABLE_II):
        assert len(col["metrics"]) == len(paper.ROWS) and col["diverged"] == 0
        bad += _off_figures([dict(trajectory=Lissajous(c.k_rad_s, c.yaw_rate_rad_s), seed=s, duration_s=6 * math.pi / c.k_rad_s,
                                  controller_options=opts) for s in SEEDS], col["metrics"], f"{law} {c.label}")
    assert not bad, bad


def test_adaptive_table2() -> None:
    """README "Default off" (adaptive INDI): Table II on the held-out seeds 10–29, fixed model
    and adaptive INDI: each column's mean RMS position and yaw error, and on how many seeds
    adaptive INDI was better (exactly: the simulator is deterministic)."""
    seeds = range(10, 30)
    entry = _table("adaptive-table2", seeds)
    bad = []
    per_seed = {}
    for name, adapt in (("fixed", False), ("adaptive", True)):
        opts = iq.ControllerOptions(adapt_effectiveness=adapt)
        for i, (col, c) in enumerate(zip(entry[name], paper.TABLE_II)):
            assert col["column"] == c.label and col["diverged"] == 0
            res = iq.simulate_many([dict(trajectory=Lissajous(c.k_rad_s, c.yaw_rate_rad_s), seed=s, duration_s=6 * math.pi / c.k_rad_s,
                                         controller_options=opts) for s in seeds], metrics_only=True)
            per_seed[(name, i)] = np.array([[r.rms_pos_err_m * 100.0, r.rms_yaw_err_deg] for r in res])
            for j, key in enumerate(("rms_pos_err_cm", "rms_yaw_err_deg")):
                got = float(np.mean(per_seed[(name, i)][:, j]))
                if got != pytest.approx(col["metrics"][key]["mean"], rel=REL):
                    bad.append(f"{name} {c.label} {key}: {got:.3f}, results file {col['metrics'][key]['mean']}")
    for i, c in enumerate(paper.TABLE_II):
        for j, key in enumerate(("adaptive_minus_fixed", "adaptive_minus_fixed_yaw")):
            lower = int(np.sum(per_seed[("adaptive", i)][:, j] < per_seed[("fixed", i)][:, j]))
            if lower != entry[key][i]["lower"]:
                bad.append(f"{c.label} {key}: adaptive better on {lower}, results file {entry[key][i]['lower']}")
    assert not bad, bad


@pytest.mark.parametrize("name", sorted(MANEUVERS))
def test_maneuver_figures(name: str) -> None:
    """The maneuvers, seeds 0–9: RMS and max position error and yaw RMS."""
    m = MANEUVERS[name]()
    want = next(r for r in _table("maneuvers", SEEDS) if r["maneuver"] == name)["metrics"]
    assert "rms_pos_err_cm" in want
    bad = _off_figures([dict(trajectory=m, seed=s, duration_s=m.lap_time_s + SETTLE_S) for s in SEEDS], want, name)
    assert not bad, bad


def test_vehicle_and_rate_table() -> None:
    """README "Racer at 2 kHz": Table II for {default, racer} × {500 Hz, 2 kHz}, seeds 0–9, the
    mean of every cell of the results file (5 %)."""
    rows = _table("vehicle-rate", SEEDS)
    assert {(r["vehicle"], r["rate_hz"]) for r in rows} == {(v, h) for v in ("default", "racer") for h in (500.0, 2000.0)}
    for row in rows:
        vehicle, rate_hz = row["vehicle"], row["rate_hz"]
        q = iq.Quadrotor.preset(vehicle)
        for cell, c in zip(row["columns"], paper.TABLE_II):
            want = cell["rms_pos_err_cm"]["mean"]
            got = _mean_rms_cm([dict(trajectory=Lissajous(c.k_rad_s, c.yaw_rate_rad_s), quad=q, seed=s, rate_hz=rate_hz,
                                     duration_s=6 * math.pi / c.k_rad_s) for s in SEEDS])
            assert got == pytest.approx(want, rel=REL), f"{vehicle} {rate_hz:g} Hz {c.label}: {got:.3f} cm, results file {want}"


@pytest.mark.parametrize("law", ["euler", "quaternion"])
def test_ideal_plant_table2(law: str) -> None:
    """README: the ideal plant's Table II RMS position error, seed 0, each attitude law."""
    opts = iq.ControllerOptions(attitude=law)
    got = [_mean_rms_cm([dict(trajectory=Lissajous(c.k_rad_s, c.yaw_rate_rad_s), plant=iq.Plant.ideal(), seed=0,
                              duration_s=6 * math.pi / c.k_rad_s, controller_options=opts)]) for c in paper.TABLE_II]
    # The README prints two decimals: a 5 % band around 0.11 is narrower than that rounding, so
    # the pin is 5 % or the rounding half-step (0.005 cm), whichever is larger.
    for g, want in zip(got, _table("table2-ideal", range(1))[law]):
        assert abs(g - want) <= max(REL * want, 0.005), (law, got, want)


def test_race_figure() -> None:
    """The race (racer, 2 kHz, two laps at 15.5 m/s), seeds 0–9: every row of its table."""
    q = iq.Quadrotor.racer()
    tr = race(15.5, 2, quad=q)
    want = _table("race", SEEDS)["metrics"]
    assert "rms_pos_err_cm" in want
    bad = _off_figures([dict(trajectory=tr, quad=q, seed=s, duration_s=tr.lap_time_s, rate_hz=2000.0) for s in SEEDS], want, "race")
    assert not bad, bad


def test_race_variants_and_racer_hover() -> None:
    """The README's figures beside the race table (seeds 0–9, RMS position error): the Euler
    law, snap feed-forward off, forward yaw, the IMU at 2 kHz with the default gains and with
    gains designed for its 2 ms delay; and the racer's 5 s hover at 2 kHz (seed 0)."""
    q = iq.Quadrotor.racer()
    tr = race(15.5, 2, quad=q)
    imu = iq.Plant.default().replace(imu_rate_hz=2000.0)
    flown = {
        "euler": dict(trajectory=tr, controller_options=iq.ControllerOptions(attitude="euler")),
        "snap-feedforward-off": dict(trajectory=tr, features=iq.Features(snap_feedforward=False)),
        "forward-yaw": dict(trajectory=race(15.5, 2, quad=q, yaw="forward")),
        "imu-2khz": dict(trajectory=tr, plant=imu),
        "imu-2khz-designed": dict(trajectory=tr, plant=imu, gains=iq.Gains.from_poles(q, **iq.Gains.design_poles(q, rate_hz=2000.0,
                                                                                                               imu_delay_s=0.002))),
    }
    want = _table("race-variants", SEEDS)
    assert set(want) == {*flown, "racer-hover"}, sorted(want)
    bad = []
    for name, v in flown.items():
        got = _mean_rms_cm([dict(v, quad=q, seed=s, duration_s=v["trajectory"].lap_time_s, rate_hz=2000.0) for s in SEEDS])
        if want[name]["diverged"] != 0 or got != pytest.approx(want[name]["rms_pos_err_cm"]["mean"], rel=REL):
            bad.append(f"{name}: {got:.3f} cm, results file {want[name]}")
    hover = _mean_rms_cm([dict(trajectory=iq.trajectories.Hover(), quad=q, seed=0, duration_s=5.0, rate_hz=2000.0)])
    if hover != pytest.approx(want["racer-hover"]["rms_pos_err_cm"]["mean"], rel=REL):
        bad.append(f"racer hover: {hover:.3f} cm, results file {want['racer-hover']}")
    assert not bad, bad


def test_race_breakdown() -> None:
    """README "Where the error comes from" (the race, seeds 0–9): the RMS error with each effect
    group of the realistic plant at its ideal value, in the ideal plant, and per axis of the
    realistic flights with the height above the reference. Each RMS within 5 %; the largest
    change by the groups the README bounds together within 5 % or 0.005 cm."""
    q = iq.Quadrotor.racer()
    tr = race(15.5, 2, quad=q)
    real, ideal = iq.Plant.default(), iq.Plant.ideal()

    def off(*fields: str) -> iq.Plant:
        return real.replace(**{f: getattr(ideal, f) for f in fields})

    plants = {
        "drag": off("rotor_drag", "body_drag", "aero_moment"),
        "esc-battery": off("esc_mismatch", "battery_sag"),
        "wind": off("constant_wind", "gusts"),
        "latency": off("mocap_latency", "mocap_latency_jitter_s", "imu_delay_s", "encoder_delay_s", "actuator_delay_s"),
        "vibration": real.replace(vibration_accel_m_s2=0.0, vibration_gyro_rad_s=0.0),
        "noise": off("sensor_noise", "sensor_biases"),
        "vehicle": off("mass_factor", "inertia_factors", "k_tau_factors", "k_mu_z_factors", "j_rz_factor", "motor_time_constant_factor",
                       "com_offset_m"),
        "ideal": ideal,
    }
    want = _table("race-breakdown", SEEDS)
    # The realistic race with its whole log: its RMS, per axis and height above the reference.
    flights = [iq.simulate(tr, quad=q, seed=s, duration_s=tr.lap_time_s, rate_hz=2000.0) for s in SEEDS]
    got = {"realistic": float(np.mean([f.metrics.rms_pos_err_m for f in flights])) * 100.0}
    got.update({n: _mean_rms_cm([dict(trajectory=tr, quad=q, plant=p, seed=s, duration_s=tr.lap_time_s, rate_hz=2000.0) for s in SEEDS])
                for n, p in plants.items()})
    bad = [f"{n}: {g:.3f} cm, results file {want[n]}" for n, g in got.items()
           if want[n]["diverged"] != 0 or g != pytest.approx(want[n]["rms_pos_err_cm"]["mean"], rel=REL)]
    together = ("wind", "latency", "vibration", "noise", "vehicle")
    w = {n: want[n]["rms_pos_err_cm"]["mean"] for n in got}
    change, change_want = (max(abs(d[n] - d["realistic"]) for n in together) for d in (got, w))
    if abs(change - change_want) > max(REL * change_want, 0.005):
        bad.append(f"largest change of {together}: {change:.3f} cm, results file {change_want:.3f}")
    axes, height = [], []
    for f in flights:
        e = f.position_m - f.ref_position_m
        axes.append(np.sqrt(np.mean(e**2, axis=0)) * 100.0)
        height.append(-e[:, 2].min() * 100.0)
    for i, (g, s) in enumerate(zip(np.mean(axes, axis=0), want["per_axis_rms_cm"])):
        if g != pytest.approx(s["mean"], rel=REL):
            bad.append(f"axis {'xyz'[i]}: {g:.3f} cm, results file {s['mean']}")
    if np.mean(height) != pytest.approx(want["max_height_above_cm"]["mean"], rel=REL):
        bad.append(f"height above the reference: {np.mean(height):.3f} cm, results file {want['max_height_above_cm']}")
    assert not bad, bad


# --- The ablation, faults and sensitivity tables ---------------------------------------------
# Each test re-flies its table and compares every figure with the results file's cell. A cell
# marked † (a flight with max error ≥ 25 cm: the vehicle lost the reference) is chaotic, not a
# figure of merit: it is pinned by its † and divergence count only.


def _num(cell: object) -> float:
    return float(cell) if isinstance(cell, (int, float)) else float(str(cell).replace("*", "").split()[0])


def test_ablation_figures() -> None:
    """README "Ablation": 10 variants × 3 flights × seeds 0–1, RMS position [cm] and yaw [deg]."""
    from indiquad.cli import ABLATIONS

    data = _table("ablation", range(2))
    assert [r["variant"] for r in data] == [name for name, _ in ABLATIONS]
    rows = [[r["variant"], *r["cells"]] for r in data]
    base = iq.Plant.default()
    windy = base.replace(wind_mean_m_s=[3.0, -2.0, 0.0], gust_sigma_m_s=[1.0, 1.0, 0.5])
    cases = [(1.125, 0.0, base), (0.9, math.pi, base), (0.9, 0.0, windy)]
    scen = [dict(trajectory=Lissajous(k, yr), plant=p, seed=s, duration_s=6 * math.pi / k, features=feat)
            for _, feat in ABLATIONS for k, yr, p in cases for s in range(2)]
    res = iq.simulate_many(scen, metrics_only=True)
    bad = []
    for v, ((name, _), row) in enumerate(zip(ABLATIONS, rows)):
        got = [float(np.mean([r.rms_pos_err_m for r in res[6 * v + 2 * c:6 * v + 2 * c + 2]])) * 100.0 for c in range(3)]
        got.append(float(np.mean([r.rms_yaw_err_deg for r in res[6 * v:6 * v + 2]])))
        for col, (g, cell) in enumerate(zip(got, row[1:])):
            want = _num(cell)
            if name.startswith("rate feedback on the filtered gyro") and col == 1:
                # This flight loses the reference (max error 1.2-1.3 m on both seeds): held to
                # "lost", i.e. more than 10x the full controller's figure, not to 5 %.
                if not g > 10 * _num(rows[0][2]):
                    bad.append(f"{name} [{col}]: {g:.2f}, expected the flight to be lost")
            elif g != pytest.approx(want, rel=REL):
                bad.append(f"{name} [{col}]: {g:.3f}, results file {want}")
    assert not bad, bad


def test_fault_figures() -> None:
    """README "Faults": every fault, seeds 0–2, INDI and baseline RMS and max [cm], in bound."""
    from indiquad import faults as F

    data = _table("faults", range(3))
    assert [r["fault"] for r in data] == [f.name for f in F.FAULTS]
    bad = []
    for row, res in zip(data, F.run(seeds=3)):
        # The README's columns: RMS, max, in bound (the CLI's sat column is in the file only).
        for kind, flown in (("indi", res.full), ("baseline", res.base)):
            got = F._cells(flown)
            for i in (0, 1, 3):
                g, want = got[i], row[kind][i]
                if isinstance(g, float):
                    if not isinstance(want, float) or g != pytest.approx(want, rel=REL):
                        bad.append(f"{row['fault']} {kind}: {g:.3f}, results file {want}")
                elif g != want:
                    bad.append(f"{row['fault']} {kind}: {g!r}, results file {want!r}")
    assert not bad, bad


def test_adaptive_fault_figures() -> None:
    """README "The fault table with adaptive INDI": the listed faults on the held-out seeds
    10–19, RMS / max [cm] for INDI, adaptive INDI and the baseline."""
    from indiquad import faults as F

    data = _table("faults-adaptive", range(10, 20))
    by_name = {f.name: f for f in F.FAULTS}
    faults = [by_name[r["fault"]] for r in data]
    bad = []
    for row, res in zip(data, F.run(faults, seeds=10, seed_start=10)):
        for kind, flown in (("indi", res.full), ("adaptive", res.adaptive), ("baseline", res.base)):
            for g, want in zip(F._cells(flown)[:2], row[kind][:2]):
                if g != pytest.approx(_num(want), rel=REL):
                    bad.append(f"{row['fault']} {kind}: {g:.3f}, results file {want}")
    assert not bad, bad


def test_sensitivity_figures() -> None:
    """README "Hardware timing": the table's 24 rows × 4 columns × on/off, seeds 0–2."""
    from indiquad import sensitivity as S

    data = _table("sensitivity", range(3))
    sweeps = {s.name: s for s in S.SWEEPS}
    cfgs = []
    for row in data:
        sw = sweeps[row["parameter"]]
        plant = sw.apply(iq.Plant.default(), row["value"])
        for var in ("on", "off"):
            for c in paper.TABLE_II:
                sc = dict(trajectory=Lissajous(c.k_rad_s, c.yaw_rate_rad_s), plant=plant, duration_s=6.0 * math.pi / c.k_rad_s,
                          controller_options=S.controller_options(var, plant))
                cfgs += [S.Config(sw.name, row["value"], var, c, s, dict(sc, seed=s)) for s in range(3)]
    flights = S.run(cfgs)
    assert len(data) == 24 and len(flights) == 24 * 8 * 3
    bad = []
    for i, row in enumerate(data):
        by = {(d["column"], d["compensation"]): results._sensitivity_cell(d) for d in row["cells"]}
        # The README's cells: per column, on then off.
        for j in range(8):
            c, var = paper.TABLE_II[j // 2], ("on", "off")[j % 2]
            want = by[(c.label, var)]
            got = S.cell(flights[24 * i + 3 * (4 * (j % 2) + j // 2):][:3]).markdown()
            if "†" in want or "div" in want or "diverged" in want:
                # Chaotic: the same flags (†, divergence count), not the number.
                if got.split(" ", 1)[-1] != want.split(" ", 1)[-1] or ("†" in got) != ("†" in want):
                    bad.append(f"{row['parameter']} = {row['value']:g}, {c.label} {var}: {got}, results file {want}")
            elif "†" in got or "div" in got or _num(got) != pytest.approx(_num(want), rel=REL):
                bad.append(f"{row['parameter']} = {row['value']:g}, {c.label} {var}: {got}, results file {want}")
    assert not bad, bad


# --- The README is the rendering of the results file ------------------------------------------


def test_readme_regions_are_the_rendering_of_the_results_file() -> None:
    """Every results table of the README sits in a marked region, and each region is exactly the
    rendering of docs/results.json: a hand edit of a README figure fails here, and so does a
    results file regenerated without the README (``indiquad results --no-fly`` renders it)."""
    text = README.read_text(encoding="utf-8")
    found = results.regions(text)
    assert sorted(found) == sorted(results.REGIONS), "README regions differ from indiquad.results.REGIONS"
    assert sorted(RESULTS["tables"]) == sorted(results.TABLES)
    stale = [name for name, body in results.regions(results.render_readme(text, RESULTS)).items() if body != found[name]]
    assert not stale, f"README regions not rendered from docs/results.json: {stale} (run indiquad results --no-fly)"


def test_results_file_is_written_as_the_cli_writes_it() -> None:
    """The committed file is byte for byte what :func:`indiquad.results.dumps` writes (sorted keys,
    the fixed rounding), with the schema version and each table's provenance."""
    path = ROOT / results.DEFAULT_FILE
    assert path.read_text(encoding="utf-8") == results.dumps(RESULTS)
    assert RESULTS["schema_version"] == results.SCHEMA_VERSION
    for name, entry in RESULTS["tables"].items():
        assert {"command", "setup", "data", "indiquad_version"} <= set(entry), name
        assert entry["setup"].get("seeds", [entry["setup"].get("seed")]) != [None], name


def test_render_readme_replaces_only_the_regions() -> None:
    doc = {"tables": {"table2-ideal": {"data": {"quaternion": [1.0, 2.0, 3.0, 4.0], "euler": [0.5, 0.25, 0.125, 1.0]}},
                      "race": RESULTS["tables"]["race"]}}
    text = ("a <!-- results:ideal-euler -->old<!-- /results:ideal-euler --> b\n"
            "- item:\n\n  <!-- results:race -->\n  | old |\n  <!-- /results:race -->\ntail\n")
    new = results.render_readme(text, doc)
    assert new.startswith("a <!-- results:ideal-euler -->0.50 / 0.25 / 0.12 / 1.00<!-- /results:ideal-euler --> b\n- item:\n\n")
    assert new.endswith("  <!-- /results:race -->\ntail\n")
    body = results.regions(new)["race"].strip("\n ").split("\n")
    assert all(line.startswith("  |") for line in body[1:]) and body[0].startswith("| metric |"), body
    with pytest.raises(KeyError, match="unknown-x"):
        results.render_readme("<!-- results:unknown-x -->x<!-- /results:unknown-x -->", doc)


@pytest.mark.parametrize(("argv", "arg"), [(["--only", "nope"], "--only"), (["--readme", "/nonexistent/README.md"], "--readme"),
                                            (["--file", "/nonexistent/dir/results.json", "--readme", str(README), "--no-fly"], "--file")])
def test_results_cli_rejects_bad_arguments(argv: list[str], arg: str, capsys: pytest.CaptureFixture[str]) -> None:
    from indiquad import cli

    try:
        rc = cli.main(["results", *argv])
    except SystemExit as e:
        rc = int(e.code or 0)
    assert rc == 2
    assert f"argument {arg}" in capsys.readouterr().err


def test_results_no_fly_renders_the_committed_readme_unchanged(tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``indiquad results --no-fly`` on a copy of the README and the file: nothing flown, the
    README rewritten from the file, byte for byte the committed one."""
    from indiquad import cli

    (tmp_path / "docs").mkdir()
    readme = tmp_path / "README.md"
    readme.write_text(README.read_text(encoding="utf-8"), encoding="utf-8")
    (tmp_path / results.DEFAULT_FILE).write_text((ROOT / results.DEFAULT_FILE).read_text(encoding="utf-8"), encoding="utf-8")
    assert cli.main(["results", "--no-fly", "--readme", str(readme)]) == 0
    assert readme.read_text(encoding="utf-8") == README.read_text(encoding="utf-8")
    assert "0 changed" in capsys.readouterr().out


def test_results_update_keeps_the_other_tables(tmp_path: pathlib.Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Re-flying one table (``--only``) replaces its entry and keeps every other entry as it was."""
    file = tmp_path / "results.json"
    results.save({"schema_version": results.SCHEMA_VERSION, "tables": {"kept": {"data": [1.0]}, "new": {"data": [0.0]}}}, file)
    fake = results.Table("new", "a test table", lambda _root: {"command": "c", "setup": {"seeds": [0]}, "data": [0.123456789]})
    monkeypatch.setitem(results.TABLES, "new", fake)
    doc = results.update(["new"], file, tmp_path, "9.9.9")
    assert doc == results.load(file)
    assert doc["tables"]["kept"] == {"data": [1.0]}
    assert doc["tables"]["new"] == {"command": "c", "setup": {"seeds": [0]}, "data": [0.123456789], "indiquad_version": "9.9.9"}
    assert results._r(0.123456789) == 0.123457 and results._r(math.nan) is None

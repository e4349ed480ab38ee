"""The README's headline figures, pinned: the simulator is deterministic, so each mean over the
held-out seeds 0–9 must stay within 5 % of the value the README prints (a 5 % regression fails;
an improvement also fails, and then the README and this file are updated together).

Sources: README "Results: Table II reproduced" (both attitude laws), "Inverted flight"
(maneuvers), "Racer at 2 kHz" (the race).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import indiquad as iq
from indiquad import paper
from indiquad.cli import SETTLE_S
from indiquad.trajectories import MANEUVERS, Lissajous, race

SEEDS = range(10)
REL = 0.05

# RMS position error [cm], mean over seeds 0-9, per Table II column (k=1.125, k=0.9, ψ̇=π/2, ψ̇=π).
TABLE2_CM = {
    "quaternion": (1.75, 1.02, 1.06, 1.10),
    "euler": (1.73, 1.03, 1.10, 1.31),
}
MANEUVER_CM = {"loop": 1.85, "roll": 1.93, "split-s": 2.51, "flip": 1.59}
RACE_CM = 4.56


def _mean_rms_cm(scenarios: list[dict[str, object]]) -> float:
    res = iq.simulate_many(scenarios, metrics_only=True)
    return float(np.mean([r.rms_pos_err_m for r in res])) * 100.0


@pytest.mark.parametrize("law", sorted(TABLE2_CM))
def test_table2_figures(law: str) -> None:
    opts = iq.ControllerOptions(attitude=law)
    got = [_mean_rms_cm([dict(trajectory=Lissajous(c.k_rad_s, c.yaw_rate_rad_s), seed=s, duration_s=6 * math.pi / c.k_rad_s,
                              controller_options=opts) for s in SEEDS]) for c in paper.TABLE_II]
    for g, want, c in zip(got, TABLE2_CM[law], paper.TABLE_II):
        assert g == pytest.approx(want, rel=REL), f"{law} {c.label}: {g:.3f} cm, README {want}"


@pytest.mark.parametrize("name", sorted(MANEUVER_CM))
def test_maneuver_figures(name: str) -> None:
    m = MANEUVERS[name]()
    got = _mean_rms_cm([dict(trajectory=m, seed=s, duration_s=m.lap_time_s + SETTLE_S) for s in SEEDS])
    assert got == pytest.approx(MANEUVER_CM[name], rel=REL), f"{name}: {got:.3f} cm"


def test_race_figure() -> None:
    q = iq.Quadrotor.racer()
    tr = race(15.5, 2, quad=q)
    got = _mean_rms_cm([dict(trajectory=tr, quad=q, seed=s, duration_s=tr.lap_time_s, rate_hz=2000.0) for s in SEEDS])
    assert got == pytest.approx(RACE_CM, rel=REL), f"race: {got:.3f} cm"

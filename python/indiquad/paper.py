"""The paper's published numbers (Tal & Karaman, CDC 2018, Table II and Sec. IV)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from . import _core


@dataclass(frozen=True)
class Table2Column:
    """One column of Table II (lengths in cm, angles in deg, as printed)."""

    k_rad_s: float
    yaw_rate_rad_s: float
    rms_pos_err_cm: float
    max_pos_err_cm: float
    rms_yaw_err_deg: float
    max_yaw_err_deg: float
    rms_speed_m_s: float
    max_speed_m_s: float
    rms_thrust_acc_m_s2: float
    max_thrust_acc_m_s2: float

    @property
    def label(self) -> str:
        yr = {0.0: "0", math.pi / 2: "π/2", math.pi: "π"}.get(self.yaw_rate_rad_s, f"{self.yaw_rate_rad_s:g}")
        return f"k={self.k_rad_s:g}, ψ̇={yr}"


TABLE_II: tuple[Table2Column, ...] = (
    Table2Column(1.125, 0.0, 4.0, 9.4, 15.0, 36.0, 4.2, 8.2, 13.0, 19.0),
    Table2Column(0.9, 0.0, 1.8, 4.1, 6.7, 14.0, 3.3, 6.6, 11.0, 15.0),
    Table2Column(0.9, math.pi / 2, 2.0, 4.8, 6.7, 21.0, 3.3, 6.6, 11.0, 15.0),
    Table2Column(0.9, math.pi, 2.8, 6.5, 5.0, 16.0, 3.3, 6.6, 11.0, 15.0),
)

#: The rows of Table II as printed by ``indiquad table2`` and the README: label, the
#: :class:`~indiquad.Metrics` field (SI), the :class:`Table2Column` field and the scale from the
#: one to the other (m → cm).
ROWS: tuple[tuple[str, str, str, float], ...] = (
    ("RMS ‖x − x_ref‖ [cm]", "rms_pos_err_m", "rms_pos_err_cm", 100.0),
    ("max ‖x − x_ref‖ [cm]", "max_pos_err_m", "max_pos_err_cm", 100.0),
    ("RMS |ψ − ψ_ref| [deg]", "rms_yaw_err_deg", "rms_yaw_err_deg", 1.0),
    ("max |ψ − ψ_ref| [deg]", "max_yaw_err_deg", "max_yaw_err_deg", 1.0),
    ("RMS ‖v‖ [m/s]", "rms_speed_m_s", "rms_speed_m_s", 1.0),
    ("max ‖v‖ [m/s]", "max_speed_m_s", "max_speed_m_s", 1.0),
    ("RMS ‖a − g i_z‖ [m/s²]", "rms_thrust_acc_m_s2", "rms_thrust_acc_m_s2", 1.0),
    ("max ‖a − g i_z‖ [m/s²]", "max_thrust_acc_m_s2", "max_thrust_acc_m_s2", 1.0),
)

#: The journal version's 3-D trajectory on its 609 g vehicle at 2 kHz (Tal & Karaman, IEEE TCST
#: 29(3), 2021, Sec. V-B, Table III, forward yaw): the hardware figures a race is compared with,
#: keyed like the Table II fields (the others were not published in this form).
TCST_3D: dict[str, float] = {"rms_pos_err_cm": 6.6, "max_speed_m_s": 12.9, "max_thrust_acc_m_s2": 20.8}
TCST_CONTROL_RATE_HZ = 2000.0

#: Sec. IV-A: loop rates and filter of the experiments.
CONTROL_RATE_HZ = 500.0
IMU_RATE_HZ = 100.0
MOCAP_RATE_HZ = 360.0
ENCODER_RATE_HZ = 400.0
FILTER_CUTOFF_RAD_S: float = _core.FILTER_CUTOFF_RAD_S


def column_for(k: float, yaw_rate: float) -> Table2Column | None:
    """The Table II column flown with these parameters, if there is one."""
    for c in TABLE_II:
        if abs(c.k_rad_s - k) < 1e-9 and abs(c.yaw_rate_rad_s - yaw_rate) < 1e-6:
            return c
    return None

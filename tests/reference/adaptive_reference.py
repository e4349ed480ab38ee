"""Numpy reference of adaptive INDI (``docs/controller-step.md``, "Adaptive INDI", issue 14).

Written from the doc only: the estimator's regression rows, the running-mean increments, the
scalar RLS update with forgetting, gate, covariance bound and projection, and the scaled model
(G1 with column i scaled by eta_i in rows mu_x, mu_y, T and by zeta_i in row mu_z; the estimator
keeps zeta = eta, every row updating the one eta).  The scaled
G1 is inverted with ``numpy.linalg.inv`` here, not with the closed form the Rust core uses.
"""

from __future__ import annotations

import numpy as np

#: Defaults of the doc's "Adaptive INDI" section.
FORGETTING = 0.9998
P0 = 0.02
MAX_TRACE = 0.08
SIGMA_T_N = 2e-2
SIGMA_MU_NM = 1e-3
SIGMA_YAW_NM = 1e-2
GATE = 1.0
MAX_STEP = 4e-3
ROWS_PER_STEP = 2
MIN_SCALE, MAX_SCALE = 0.25, 2.0
SETTLE_STEPS = 250
WINDOW = 32
#: Motor time constants ("Motor time constants"): forgetting, gate [rad/s^2], samples before
#: the first estimate.
LAG_FORGETTING = 0.9995
LAG_GATE = 300.0
LAG_MIN_SAMPLES = 500.0


def scaled_g1(g1: np.ndarray, eta: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """G1 with column i scaled by eta_i in rows mu_x, mu_y, T (0, 1, 3) and zeta_i in row mu_z."""
    s = np.vstack([eta, eta, zeta, eta])
    return np.asarray(g1, float) * s


class ReferenceEstimator:
    """The effectiveness estimator of the doc (one instance per controller)."""

    def __init__(self) -> None:
        self.eta = np.ones(4)
        self.zeta = np.ones(4)
        self.p_a = P0 * np.eye(4)
        self.ref: np.ndarray | None = None  # running mean r of [w^2 (4), w_dot (4), wrench (4)]
        self.count = 0
        self.settling = SETTLE_STEPS
        self.row = 0  # the regression row of the next update, in turn: mu_x, mu_y, T, mu_z

    @staticmethod
    def _rls(theta, p, phi, y, sigma):
        if float(phi @ phi) <= (GATE * sigma) ** 2 or not np.isfinite(y):
            return theta, p
        pphi = p @ phi
        den = FORGETTING * sigma**2 + float(phi @ pphi)
        if not (np.isfinite(den) and den > 0):
            return theta, p
        k = pphi / den
        step = np.clip(k * (y - float(phi @ theta)), -MAX_STEP, MAX_STEP)
        theta_n = np.clip(theta + step, MIN_SCALE, MAX_SCALE)
        p_n = (p - np.outer(k, pphi)) / FORGETTING
        p_n = 0.5 * (p_n + p_n.T)
        tr = float(np.trace(p_n))
        if tr > MAX_TRACE:
            p_n = p_n * (MAX_TRACE / tr)
        if np.all(np.isfinite(theta_n)) and np.all(np.isfinite(p_n)):
            return theta_n, p_n
        return theta, p

    def step(self, g1, g2, J, m, w_f, w_f_dot, om_f, om_f_dot, a_fb, freeze: bool) -> None:
        """One update on the filtered signals (nominal G1, G2, J, m)."""
        sig = np.concatenate([w_f, w_f_dot, om_f, om_f_dot, a_fb])
        if not np.all(np.isfinite(sig)):
            self.count = 0
            return
        mu = J @ om_f_dot + np.cross(om_f, J @ om_f)
        now = np.concatenate([w_f * w_f, w_f_dot, mu, [m * a_fb[2]]])
        prev = now if self.count == 0 or self.ref is None else self.ref
        self.ref = prev + (now - prev) / WINDOW
        if freeze or self.settling > 0:
            self.settling = max(self.settling - 1, 0)
            self.count = 0
            return
        ready = self.count >= WINDOW
        self.count = min(self.count + 1, WINDOW)
        if not ready:
            return
        d = now - prev
        dw2, dwd, dy = d[0:4], d[4:8], d[8:12]
        rows = ((g1[0] * dw2, dy[0], SIGMA_MU_NM), (g1[1] * dw2, dy[1], SIGMA_MU_NM), (g1[3] * dw2, dy[3], SIGMA_T_N),
                (g1[2] * dw2, dy[2] - float(g2[2] @ dwd), SIGMA_YAW_NM))
        for _ in range(ROWS_PER_STEP):
            phi, y, sigma = rows[self.row]
            self.row = (self.row + 1) % 4
            self.eta, self.p_a = self._rls(self.eta, self.p_a, phi, y, sigma)
        self.zeta = self.eta.copy()


def speed_of_pwm(poly, zeta: np.ndarray) -> np.ndarray:
    """p^-1(zeta) of the doc, per element: 0 at or below c0, else 2 dz / (c1 + sqrt(c1^2 + 4 c2 dz))."""
    c0, c1, c2 = (float(c) for c in poly)
    dz = np.asarray(zeta, float) - c0
    pos = np.maximum(dz, 0.0)
    return np.where(dz <= 0.0, 0.0, 2.0 * pos / (c1 + np.sqrt(c1 * c1 + 4.0 * c2 * pos)))


class ReferenceMotorLag:
    """The doc's motor time-constant row. ``delay`` and ``lowpass``: fresh instances of the
    reference's alignment delay line (motor periods) and Butterworth-2 (4 channels)."""

    def __init__(self, delay, lowpass, tau_m: float, pwm_poly) -> None:
        self.delay, self.lowpass = delay, lowpass
        self.tau_m, self.poly = float(tau_m), pwm_poly
        self.last_pwm: np.ndarray | None = None
        self.s_xy, self.s_yy, self.n = np.zeros(4), np.zeros(4), np.zeros(4)
        self.tau = np.full(4, self.tau_m)

    def step(self, w_f, w_f_dot, pwm, freeze: bool) -> None:
        applied = np.asarray(pwm, float).copy() if self.last_pwm is None else self.last_pwm
        self.last_pwm = np.asarray(pwm, float).copy()
        u_f, _ = self.lowpass.step(self.delay.step(speed_of_pwm(self.poly, applied)))
        if freeze or not (np.all(np.isfinite(w_f)) and np.all(np.isfinite(w_f_dot))):
            return
        for i in range(4):
            x, y = u_f[i] - w_f[i], w_f_dot[i]
            if abs(y) < LAG_GATE:
                continue
            self.s_xy[i] = LAG_FORGETTING * self.s_xy[i] + x * y
            self.s_yy[i] = LAG_FORGETTING * self.s_yy[i] + y * y
            self.n[i] = LAG_FORGETTING * self.n[i] + 1.0
            if self.n[i] >= LAG_MIN_SAMPLES:
                self.tau[i] = min(max(self.s_xy[i] / self.s_yy[i], MIN_SCALE * self.tau_m), MAX_SCALE * self.tau_m)

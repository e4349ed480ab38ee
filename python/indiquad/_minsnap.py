"""Minimum-snap piecewise polynomials (Mellinger & Kumar, ICRA 2011), solved as one
equality-constrained quadratic program per axis (its KKT linear system, with numpy).

Per segment i of duration Tᵢ and axis, p_i(τ) = Σ_{k=0}^{9} c_{ik} τᵏ. The cost is
Σᵢ ∫₀^{Tᵢ} (p_i⁽⁴⁾(τ))² dτ = cᵀQc. The constraints are: p_i(0) = wᵢ and p_i(Tᵢ) = wᵢ₊₁ (through
every waypoint); derivatives 1..4 continuous at interior waypoints (C⁴, as the controller needs
snap); and the vehicle at rest at both ends with velocity, acceleration, jerk and snap zero, so
that holding the last point afterwards stays C⁴ (this needs degree 9 for a single segment).
Time is normalised per segment (τ = Tᵢ s, s ∈ [0, 1]) to keep the system well conditioned.
"""

from __future__ import annotations

import math

import numpy as np

DEGREE = 9
N_COEF = DEGREE + 1


def _deriv_row(n: int, s: float) -> np.ndarray:
    """Row r with r·c = dⁿ/dsⁿ Σ c_k sᵏ at s."""
    r = np.zeros(N_COEF)
    for k in range(n, N_COEF):
        r[k] = math.factorial(k) / math.factorial(k - n) * s ** (k - n)
    return r


def _snap_cost() -> np.ndarray:
    """Q with cᵀQc = ∫₀¹ (d⁴/ds⁴ Σ c_k sᵏ)² ds."""
    q = np.zeros((N_COEF, N_COEF))
    for i in range(4, N_COEF):
        for j in range(4, N_COEF):
            fi = math.factorial(i) / math.factorial(i - 4)
            fj = math.factorial(j) / math.factorial(j - 4)
            q[i, j] = fi * fj / (i + j - 7)
    return q


def solve_axis(waypoints: np.ndarray, durations: np.ndarray) -> np.ndarray:
    """Minimum-snap coefficients for one axis: (M, DEGREE + 1) ascending powers of the local time."""
    m = len(durations)
    n = m * N_COEF
    q_unit = _snap_cost()
    # Snap in real time is d⁴/ds⁴ / T⁴ and dτ = T ds, so segment i costs cᵀ Q₁ c / Tᵢ⁷.
    q = np.zeros((n, n))
    rows: list[np.ndarray] = []
    rhs: list[float] = []

    def put(seg: int, row_s: np.ndarray, scale: float) -> np.ndarray:
        r = np.zeros(n)
        r[seg * N_COEF : (seg + 1) * N_COEF] = row_s * scale
        return r

    for i, t in enumerate(durations):
        q[i * N_COEF : (i + 1) * N_COEF, i * N_COEF : (i + 1) * N_COEF] = q_unit / t**7
        rows.append(put(i, _deriv_row(0, 0.0), 1.0))
        rhs.append(float(waypoints[i]))
        rows.append(put(i, _deriv_row(0, 1.0), 1.0))
        rhs.append(float(waypoints[i + 1]))
    for i in range(m - 1):
        for d in range(1, 5):
            r = put(i, _deriv_row(d, 1.0), durations[i] ** -d) - put(i + 1, _deriv_row(d, 0.0), durations[i + 1] ** -d)
            rows.append(r)
            rhs.append(0.0)
    for d in range(1, 5):
        rows.append(put(0, _deriv_row(d, 0.0), durations[0] ** -d))
        rhs.append(0.0)
        rows.append(put(m - 1, _deriv_row(d, 1.0), durations[-1] ** -d))
        rhs.append(0.0)
    a = np.array(rows)
    k = len(rows)
    kkt = np.zeros((n + k, n + k))
    kkt[:n, :n] = 2.0 * q
    kkt[:n, n:] = a.T
    kkt[n:, :n] = a
    b = np.concatenate([np.zeros(n), np.array(rhs)])
    sol = np.linalg.solve(kkt, b)
    c_s = sol[:n].reshape(m, N_COEF)
    # Back from s = τ/T to τ: c_τ,k = c_s,k / Tᵏ.
    powers = np.arange(N_COEF)
    return c_s / durations[:, None] ** powers[None, :]

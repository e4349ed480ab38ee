"""Independent plain-numpy reference implementation of one indiquad controller step.

Written from Tal & Karaman, "Accurate Tracking of Aggressive Quadrotor Trajectories using
Incremental Nonlinear Dynamic Inversion and Differential Flatness" (CDC 2018) and from
``docs/controller-step.md`` only -- deliberately *not* from the Rust sources, so that the
agreement tests compare two independent implementations of the same contract.

Equation numbers in comments refer to the paper.  Conventions (from the doc):

* inertial frame z down, gravity ``+g i_z``; body frame FRD; ``R = [b_x b_y b_z]`` body -> inertial;
* ZYX Euler angles ``xi = [phi, theta, psi]``, ``R = Rz(psi) Ry(theta) Rx(phi)``;
* specific thrust ``tau = T/m < 0``.

The class accepts the same ``indiquad`` parameter/measurement objects as the Rust controller but
only uses attribute access, so ``types.SimpleNamespace`` objects work as well.
"""

from __future__ import annotations

import math

import numpy as np

from . import adaptive_reference as aref
from . import quaternion_reference as qref

__all__ = [
    "ReferenceController",
    "ReferenceButterworth2",
    "build_g1",
    "build_g2",
    "euler_from_rotation",
    "rotation_from_euler",
    "attitude_from_thrust_vector",
    "flatness_feedforward",
    "s_matrix",
    "s_inverse",
    "s_dot",
    "wrap_angle",
    "hover_speed",
    "g1_inverse",
    "feasible_interval",
    "steady_state_feasible",
    "prioritize_command",
    "newton_solve",
    "saturation_mask",
    "invert_wrench",
    "PRIORITY_YAW",
    "PRIORITY_THRUST",
    "PRIORITY_ROLL_PITCH",
]

E3 = np.array([0.0, 0.0, 1.0])
IZ_CROSS_T = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])  # [i_z]x^T
COS_GUARD = 1e-3  # |c| >= 1e-3, keeping its sign (sign(0) = +)
THRUST_VECTOR_EPS = 1e-6  # ||t|| below this: keep the current tilt (or i_z for the reference)

# Bits of ControlOutput.allocation_priority (docs, step 14 "Saturation priority")
PRIORITY_YAW, PRIORITY_THRUST, PRIORITY_ROLL_PITCH = 1, 2, 4
# The epsilon of the degenerate-direction rule of I(base, dir).  The doc writes "epsilon"
# without a value; read as the float64 machine epsilon (the core's scalar type here).
INTERVAL_EPS = float(np.finfo(float).eps)

# Bits of Status.invalid_inputs
BIT_POSITION, BIT_VELOCITY, BIT_ROTATION, BIT_GYRO, BIT_ACCEL, BIT_MOTORS, BIT_REFERENCE = range(7)


# --------------------------------------------------------------------------------------------
# Small helpers
# --------------------------------------------------------------------------------------------
def _vec(x, n):
    a = np.asarray(x, dtype=float).reshape(-1)
    if a.shape != (n,):
        raise ValueError(f"expected {n} elements, got shape {np.shape(x)}")
    return a.copy()


def _guard(c: float) -> float:
    """|c| >= 1e-3 keeping its sign, sign(0) = +."""
    if abs(c) >= COS_GUARD:
        return float(c)
    return COS_GUARD if c >= 0.0 else -COS_GUARD


def cross_matrix(w) -> np.ndarray:
    """[w]x such that [w]x v = w x v."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def wrap_angle(x: float) -> float:
    """Wrap to (-pi, pi]."""
    two_pi = 2.0 * math.pi
    return x + two_pi * math.floor((math.pi - x) / two_pi)


def rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_from_euler(phi, theta, psi) -> np.ndarray:
    """R = Rz(psi) Ry(theta) Rx(phi) (ZYX, body -> inertial)."""
    return rot_z(psi) @ rot_y(theta) @ rot_x(phi)


def euler_from_rotation(R) -> np.ndarray:
    """phi = atan2(R32, R33), theta = -asin(clamp(R31)), psi = atan2(R21, R11)."""
    phi = math.atan2(R[2, 1], R[2, 2])
    theta = -math.asin(min(1.0, max(-1.0, R[2, 0])))
    psi = math.atan2(R[1, 0], R[0, 0])
    return np.array([phi, theta, psi])


def s_matrix(phi, theta) -> np.ndarray:
    """Eq. (3): xi_dot = S Omega (cos(theta) guarded)."""
    sp, cp = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), _guard(math.cos(theta))
    tt = st / ct
    return np.array([[1.0, sp * tt, cp * tt], [0.0, cp, -sp], [0.0, sp / ct, cp / ct]])


def s_inverse(phi, theta) -> np.ndarray:
    """S^-1 in closed form (no division)."""
    sp, cp = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    return np.array([[1.0, 0.0, -st], [0.0, cp, sp * ct], [0.0, -sp, cp * ct]])


def s_dot(phi, theta, phi_dot, theta_dot) -> np.ndarray:
    """S_dot = dS/dphi phi_dot + dS/dtheta theta_dot (psi does not enter S)."""
    sp, cp = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), _guard(math.cos(theta))
    tt = st / ct
    ds_dphi = np.array([[0.0, cp * tt, -sp * tt], [0.0, -sp, -cp], [0.0, cp / ct, -sp / ct]])
    sec2 = 1.0 / (ct * ct)
    ds_dtheta = np.array(
        [[0.0, sp * sec2, cp * sec2], [0.0, 0.0, 0.0], [0.0, sp * st * sec2, cp * st * sec2]]
    )
    return ds_dphi * phi_dot + ds_dtheta * theta_dot


def build_g1(quad) -> np.ndarray:
    """Eq. (6): rows [mu_x, mu_y, mu_z, T] per unit omega^2."""
    ly, lx, kt, km = float(quad.l_y_m), float(quad.l_x_m), float(quad.k_tau), float(quad.k_mu_z)
    return np.array(
        [
            [ly * kt, -ly * kt, -ly * kt, ly * kt],
            [lx * kt, lx * kt, -lx * kt, -lx * kt],
            [-km, km, -km, km],
            [-kt, -kt, -kt, -kt],
        ]
    )


def build_g2(quad) -> np.ndarray:
    """Eq. (7): rotor inertia reaction torque about z."""
    j = float(quad.j_rz_kg_m2)
    g2 = np.zeros((4, 4))
    g2[2] = [-j, j, -j, j]
    return g2


def hover_speed(quad, gravity=9.80665) -> float:
    """sqrt(m g / (4 k_tau))."""
    return math.sqrt(float(quad.mass_kg) * gravity / (4.0 * float(quad.k_tau)))


def g1_inverse(g1) -> np.ndarray:
    """G1^-1 in closed form.

    The four rows of G1 (eq. 6) are mutually orthogonal (their sign patterns are the rows of a
    4x4 Hadamard matrix), so G1 G1^T = diag(|r_i|^2) and G1^-1 = G1^T diag(1/|r_i|^2): column j of
    G1^-1 is row j of G1 divided by its squared norm.  (No linear solve, independent of how the
    core inverts G1.)
    """
    g1 = np.asarray(g1, float)
    return g1.T / np.sum(g1 * g1, axis=1)[None, :]


def feasible_interval(base, direction, lo, hi, eps=INTERVAL_EPS):
    """I(base, dir) of the doc: the interval [a, b] of s with lo <= base_i + s dir_i <= hi for
    all i, or None if it is empty.  A component with |dir_i| <= eps (1 + |base_i|) constrains
    nothing if lo <= base_i <= hi and makes the interval empty otherwise.  Unconstrained ends are
    +-inf."""
    a, b = -math.inf, math.inf
    for bi, di in zip(np.asarray(base, float), np.asarray(direction, float)):
        if abs(di) <= eps * (1.0 + abs(bi)):
            if lo <= bi <= hi:
                continue
            return None
        s1, s2 = (lo - bi) / di, (hi - bi) / di
        if s1 > s2:
            s1, s2 = s2, s1
        a, b = max(a, s1), min(b, s2)
    if a > b:
        return None
    return a, b


def _clamp(x, a, b):
    return min(max(x, a), b)


def steady_state_feasible(g1_inv, mu, thrust, lo, hi) -> bool:
    """u = G1^-1 [mu_x, mu_y, mu_z, T] has every u_i in [lo, hi] (the G2 term left out)."""
    u = g1_inv @ np.array([mu[0], mu[1], mu[2], thrust], float)
    return bool(np.all((u >= lo) & (u <= hi)))


def prioritize_command(g1_inv, mu, thrust, lo, hi, k_tau, w_min, w_max):
    """Steps 1-3 of the saturation priority (doc, step 14) for an infeasible command.

    Returns (mu reduced, T reduced, bits).  lo = w_min^2, hi = w_max^2.
    """
    mx, my, mz = (float(v) for v in mu)
    T = float(thrust)
    c3, c4 = g1_inv[:, 2], g1_inv[:, 3]
    # 1. give up yaw
    iv = feasible_interval(g1_inv @ np.array([mx, my, 0.0, T]), c3, lo, hi)
    if iv is not None:
        return np.array([mx, my, _clamp(mz, *iv)]), T, PRIORITY_YAW
    # 2. give up thrust (and yaw as far as needed)
    iv = feasible_interval(g1_inv @ np.array([mx, my, 0.0, 0.0]), c4, lo, hi)
    if iv is not None:
        T = _clamp(T, *iv)
        iv_z = feasible_interval(g1_inv @ np.array([mx, my, 0.0, T]), c3, lo, hi)
        mz_new = _clamp(mz, *iv_z) if iv_z is not None else 0.0
        bits = PRIORITY_THRUST | (PRIORITY_YAW if mz_new != mz else 0)
        return np.array([mx, my, mz_new]), T, bits
    # 3. give up roll/pitch magnitude (direction kept), yaw to zero, thrust to its range
    T = _clamp(T, -4.0 * k_tau * w_max**2, -4.0 * k_tau * w_min**2)
    iv = feasible_interval(g1_inv @ np.array([0.0, 0.0, 0.0, T]), g1_inv @ np.array([mx, my, 0.0, 0.0]),
                           lo, hi)
    gamma = _clamp(iv[1], 0.0, 1.0) if iv is not None else 0.0
    return (np.array([gamma * mx, gamma * my, 0.0]), T,
            PRIORITY_YAW | PRIORITY_THRUST | PRIORITY_ROLL_PITCH)


def newton_solve(g1, g2, mu, thrust, w_f, dt, w_min, w_max, *, max_iter=8, tol=1e-10, newton=True):
    """Eq. (34) by projected Newton (doc, step 14), without the saturation priority.

    Returns (omega_c, iterations, residual).
    """
    g1, g2 = np.asarray(g1, float), np.asarray(g2, float)
    w_f = np.asarray(w_f, float)
    target = np.array([mu[0], mu[1], mu[2], thrust], float)
    res_scale = np.abs(g1).sum(axis=1) * w_max**2

    def F(w):
        return g1 @ (w * w) + g2 @ (w - w_f) / dt - target

    def resid(w):
        return float(np.max(np.abs(F(w)) / res_scale))

    w0 = np.where(np.isfinite(w_f), w_f, w_min)  # non-finite elements -> w_min
    w = np.clip(w0, w_min, w_max)
    n_max = max_iter if newton else 1
    iters = 0
    r = resid(w)
    # r is checked before the first iteration too (zero iterations if w0 already solves it);
    # the linearised inversion performs exactly one iteration.
    while (r >= tol or not newton) and iters < n_max:
        w_jac = np.maximum(w, 1e-3 * w_max)
        jac = 2.0 * g1 * w_jac[None, :] + g2 / dt  # 2 G1 diag(w) + G2/dt
        w = np.clip(w - np.linalg.solve(jac, F(w)), w_min, w_max)
        iters += 1
        r = resid(w)
    return w, iters, r


def saturation_mask(w, w_min, w_max) -> int:
    """Bit i: motor i+1 on a bound (w_i <= w_min or w_i >= w_max)."""
    m = 0
    for i, wi in enumerate(np.asarray(w, float)):
        if wi <= w_min or wi >= w_max:
            m |= 1 << i
    return m


def invert_wrench(quad, mu, thrust, w_f, dt, *, newton=True, max_iter=8, tol=1e-10,
                  prioritize=True, g1=None):
    """Step 14 in full: projected Newton on eq. (34) plus the saturation priority.

    Returns a dict with omega_c, iterations, residual, converged, saturated_motors,
    allocation_priority (the fields of ``indiquad.Inversion``) and the command finally solved
    (moment_solved, thrust_solved). ``g1``: the G1 to invert with (adaptive INDI's scaled one;
    default the quad's).
    """
    scaled = g1 is not None
    g1 = np.asarray(g1, float) if scaled else build_g1(quad)
    g2 = build_g2(quad)
    w_min, w_max = float(quad.omega_min_rad_s), float(quad.omega_max_rad_s)
    mu = np.asarray(mu, float).reshape(3)
    thrust = float(thrust)
    kw = dict(max_iter=max_iter, tol=tol, newton=newton)
    w, iters, r = newton_solve(g1, g2, mu, thrust, w_f, dt, w_min, w_max, **kw)
    sat = saturation_mask(w, w_min, w_max)
    bits = 0
    mu_s, T_s = mu.copy(), thrust
    if prioritize and (sat != 0 or not r < tol):
        # a scaled G1 has no orthogonal rows: a general inverse
        g1_inv = np.linalg.inv(g1) if scaled else g1_inverse(g1)
        lo, hi = w_min**2, w_max**2
        if not steady_state_feasible(g1_inv, mu, thrust, lo, hi):
            mu_s, T_s, bits = prioritize_command(g1_inv, mu, thrust, lo, hi, float(quad.k_tau),
                                                 w_min, w_max)
            w, iters, r = newton_solve(g1, g2, mu_s, T_s, w_f, dt, w_min, w_max, **kw)
            sat = saturation_mask(w, w_min, w_max)
    return {
        "omega_c": w,
        "iterations": iters,
        "residual": r,
        "converged": bool(r < tol),
        "saturated_motors": sat,
        "allocation_priority": bits,
        "moment_solved": mu_s,
        "thrust_solved": T_s,
    }


def attitude_from_thrust_vector(t, psi, fallback_axis):
    """Eqs. (22), (23) with the commanded body z axis n = -t/||t|| (documented sign of (22)).

    Returns (phi, theta).  If ||t|| < 1e-6, n = fallback_axis.
    """
    norm = float(np.linalg.norm(t))
    n = -np.asarray(t) / norm if norm >= THRUST_VECTOR_EPS else np.asarray(fallback_axis, float)
    sps, cps = math.sin(psi), math.cos(psi)
    # (22): phi = asin(n . (i_x s psi - i_y c psi))
    phi = math.asin(min(1.0, max(-1.0, n[0] * sps - n[1] * cps)))
    # (23): theta = atan2(n . (i_x c psi + i_y s psi), n . i_z)
    theta = math.atan2(n[0] * cps + n[1] * sps, n[2])
    return phi, theta


def flatness_feedforward(acc, jerk, snap, yaw, yaw_rate, yaw_acc, gravity=9.80665, tau_min=1.0,
                         f_ext_over_m=None):
    """Section II-B: reference attitude rate (10) and acceleration (13)-(15) from flat outputs.

    Evaluated on the reference state: t_ref = a_ref - g i_z - f_ext/m (f_ext held constant, as
    eq. (10) does; ``f_ext_over_m=None`` means zero, i.e. t_ref = a_ref - g i_z),
    tau_ref = -max(||t_ref||, tau_min).
    Returns dict with xi_ref, xi_ref_dot, xi_ref_ddot, tau_ref, tau_ref_dot, omega_ref, R_ref.
    """
    acc, jerk, snap = (np.asarray(v, float) for v in (acc, jerk, snap))
    t_ref = acc - gravity * E3
    if f_ext_over_m is not None:
        t_ref = t_ref - np.asarray(f_ext_over_m, float)
    tau = -max(float(np.linalg.norm(t_ref)), tau_min)
    phi, theta = attitude_from_thrust_vector(t_ref, yaw, E3)
    psi = float(yaw)
    R = rotation_from_euler(phi, theta, psi)
    bx, by, bz = R[:, 0], R[:, 1], R[:, 2]
    sp, cp_raw = math.sin(phi), math.cos(phi)
    cp = _guard(cp_raw)
    st, ct = math.sin(theta), math.cos(theta)
    yaw_dir = np.array([st, -ct * sp / cp, 1.0])  # [s theta, -c theta tan phi, 1]

    # Eq. (10)
    xi_dot = np.array([-by @ jerk, (bx @ jerk) / cp, 0.0]) / tau + yaw_rate * yaw_dir

    # From eq. (9): tau_dot = b_z^T j;  eq. (3): Omega = S^-1 xi_dot
    tau_dot = float(bz @ jerk)
    omega = s_inverse(phi, theta) @ xi_dot

    # Eq. (15)
    sdot = s_dot(phi, theta, xi_dot[0], xi_dot[1])
    e = R @ (
        (2.0 * tau_dot * np.eye(3) + tau * cross_matrix(omega)) @ IZ_CROSS_T @ omega
        - tau * IZ_CROSS_T @ s_inverse(phi, theta) @ sdot @ omega
    )

    # Eq. (14)
    sps, cps = math.sin(psi), math.cos(psi)
    C = np.array(
        [
            [tau * (cp_raw * sps - cps * sp * st), tau * cp_raw * cps * ct, sps * sp + cps * st * cp_raw],
            [-tau * (cp_raw * cps + sp * sps * st), tau * cp_raw * ct * sps, -cps * sp + sps * st * cp_raw],
            [-tau * ct * sp, -tau * cp_raw * st, ct * cp_raw],
        ]
    )

    # Eq. (13). Where the cos(phi) guard is inactive, the printed form with C^-1 e (solved here
    # with a 3x3 solve, independently of the core's row form). Where it is active
    # (|cos phi| < 1e-3, phi_ref near +-90 deg), docs/controller-step.md prescribes the rows of
    # eq. (10)'s left factor with the guarded cos phi instead.
    xi_ddot = np.array([-by @ snap, (bx @ snap) / cp, 0.0]) / tau + yaw_acc * yaw_dir
    if cp == cp_raw:
        cinv_e = np.linalg.solve(C, e)
    else:
        cinv_e = np.array([-by @ e, (bx @ e) / cp, 0.0]) / tau
    xi_ddot = xi_ddot - np.array([1.0, 1.0, 0.0]) * cinv_e

    # Omega_ref_dot = S^-1 (xi_ddot - S_dot Omega) (the derivative of eq. (3)'s inverse).
    omega_dot = s_inverse(phi, theta) @ (xi_ddot - sdot @ omega)

    return {
        "omega_ref_dot": omega_dot,
        "xi_ref": np.array([phi, theta, psi]),
        "xi_ref_dot": xi_dot,
        "xi_ref_ddot": xi_ddot,
        "tau_ref": tau,
        "tau_ref_dot": tau_dot,
        "omega_ref": omega,
        "R_ref": R,
        "e": e,
        "C": C,
    }


# --------------------------------------------------------------------------------------------
# Filter
# --------------------------------------------------------------------------------------------
class ReferenceButterworth2:
    """Butterworth-2 low-pass in controllable canonical form, Tustin with prewarped cutoff.

    x1' = x2, x2' = -w^2 x1 - sqrt(2) w x2 + w^2 u,   y = x1, y_dot = x2,
    (I - A dt/2) x[k+1] = (I + A dt/2) x[k] + (B dt/2)(u[k] + u[k+1]),   w = (2/dt) tan(wc dt/2).
    Vectorised over ``channels`` independent channels with identical coefficients.
    """

    def __init__(self, cutoff_rad_s, rate_hz, channels=1):
        dt = 1.0 / float(rate_hz)
        self.dt = dt
        self.channels = int(channels)
        w = (2.0 / dt) * math.tan(float(cutoff_rad_s) * dt / 2.0)
        self.omega_prewarped = w
        A = np.array([[0.0, 1.0], [-w * w, -math.sqrt(2.0) * w]])
        B = np.array([0.0, w * w])
        M = np.eye(2) - A * dt / 2.0
        self.Ad = np.linalg.solve(M, np.eye(2) + A * dt / 2.0)
        self.Bd = np.linalg.solve(M, B * dt / 2.0)
        self.reset()

    def reset(self):
        self.x = None  # (2, channels)
        self.u_prev = None

    def step(self, u):
        u = np.asarray(u, float).reshape(self.channels)
        if self.x is None:  # initialise at rest on the first sample
            self.x = np.vstack([u, np.zeros(self.channels)])
            self.u_prev = u.copy()
        self.x = self.Ad @ self.x + np.outer(self.Bd, self.u_prev + u)
        self.u_prev = u.copy()
        return self.x[0].copy(), self.x[1].copy()


# --------------------------------------------------------------------------------------------
# Controller
# --------------------------------------------------------------------------------------------
def quat_mul(p, q):
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return np.array([
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    ])


def rotation_of_quaternion(q):
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


class ReferenceLatency:
    """Step 0 of docs/controller-step.md: the mocap sample propagated over its age with the
    history of the last 64 entries (a plain list, newest last); an interval that fits with the
    newest entry (not the oldest) into MERGE_S is merged into it."""

    LEN = 64
    MERGE_S = 4.25e-3

    def __init__(self):
        self.intervals = []  # dicts: dt, q (w, x, y, z), a (inertial)

    def step(self, dt, gyro, acc_b, g, x, v, R, h, lag):
        dt = 0.0 if not self.intervals else dt
        q_prev = self.intervals[-1]["q"] if self.intervals else np.array([1.0, 0.0, 0.0, 0.0])
        dq = np.concatenate([[1.0], 0.5 * gyro * dt])
        q = quat_mul(q_prev, dq / np.linalg.norm(dq))
        q = q / np.linalg.norm(q)
        merged = None
        if len(self.intervals) >= 2 and dt > 0 and self.intervals[-1]["dt"] + dt <= self.MERGE_S:
            last = self.intervals[-1]
            merged = (last["dt"], last["a"])
            last["dt"], last["q"], last["a"] = last["dt"] + dt, q, None
        else:
            self.intervals.append({"dt": dt, "q": q, "a": None})
            self.intervals = self.intervals[-self.LEN:]
        span = sum(e["dt"] for e in self.intervals)
        new = self.intervals[-1]
        gz = g * E3

        def rec(a):
            # The newest entry's acceleration: the time-weighted mean over what it merged.
            return a if merged is None else (merged[1] * merged[0] + a * dt) / (merged[0] + dt)

        if not (math.isfinite(h) and math.isfinite(lag) and h >= 0 and lag >= 0 and h + lag <= span):
            new["a"] = rec(R @ acc_b + gz)
            return x, v, R, True
        if h + lag <= 0:
            new["a"] = rec(R @ acc_b + gz)
            return x, v, R, False
        R_hat = R
        if h > 0:
            e = 0.0
            newest_first = self.intervals[::-1]
            q_then = newest_first[-1]["q"]
            for j in range(len(newest_first) - 1):
                it, before = newest_first[j], newest_first[j + 1]
                if e + it["dt"] >= h:
                    f = (h - e) / it["dt"]
                    q_then = (1 - f) * it["q"] + f * before["q"]
                    break
                e += it["dt"]
            q_then = q_then / np.linalg.norm(q_then)
            conj = q_then * np.array([1.0, -1.0, -1.0, -1.0])
            R_hat = R @ rotation_of_quaternion(quat_mul(conj, q))
        new["a"] = rec(R_hat @ acc_b + gz)

        def window(w, weight_pos):
            sv, sx, e = np.zeros(3), np.zeros(3), 0.0
            for it in self.intervals[::-1]:
                if e >= w:
                    break
                o = min(it["dt"], w - e)
                sv += it["a"] * o
                sx += it["a"] * o * (e + o / 2)
                e += it["dt"]
            return sv, sx

        sv_hl, _ = window(h + lag, False)
        sv_h, sx_h = window(h, True)
        v_then = v + sv_hl - sv_h
        return x + v_then * h + sx_h, v + sv_hl, R_hat, False


class ReferenceDelay:
    """Step 0's alignment delay line: `periods` ≥ 0, linear interpolation."""

    def __init__(self, periods):
        self.periods = max(0.0, float(periods))
        self.past = None

    def step(self, u):
        u = np.asarray(u, float).copy()
        if self.past is None:
            self.past = [u.copy() for _ in range(16)]
        self.past = (self.past + [u])[-16:]
        k = int(math.floor(self.periods))
        f = self.periods - k
        a = self.past[-1 - k]
        return a + (self.past[-2 - k] - a) * f if f > 0 else a


class ReferenceController:
    """Numpy re-implementation of ``indiquad.Controller`` (docs/controller-step.md)."""

    def __init__(
        self,
        quad,
        gains,
        rate_hz=500.0,
        filter_cutoff_rad_s=188.5,
        gravity_m_s2=9.80665,
        features=None,
        max_invalid_steps=25,
        newton_max_iter=8,
        newton_tol=1e-10,
        tau_min_m_s2=1.0,
        inversion_dt_s=None,
        max_feedback_accel_m_s2=8.0,
        mocap_latency_s=0.0,
        mocap_velocity_lag_s=0.0,
        imu_delay_s=0.0,
        encoder_delay_s=0.0,
        attitude="quaternion",
        adapt_effectiveness=False,
    ):
        if attitude not in ("quaternion", "euler"):
            raise ValueError(f"attitude: {attitude!r}")
        self.attitude = attitude
        self.adapt_effectiveness = bool(adapt_effectiveness)
        self.mocap_latency_s = float(mocap_latency_s or 0.0)
        self.mocap_velocity_lag_s = float(mocap_velocity_lag_s or 0.0)
        self.align_periods = (float(imu_delay_s or 0.0) - float(encoder_delay_s or 0.0)) * float(rate_hz)
        self.quad = quad
        self.gains = gains
        self.rate_hz = float(rate_hz)
        self.dt = 1.0 / self.rate_hz
        # Delta t of eq. (34): the motor time constant unless overridden (docs, "Δt of eq. 34").
        self.dt_inv = float(quad.motor_time_constant_s if inversion_dt_s is None else inversion_dt_s)
        self.g = float(gravity_m_s2)
        self.max_invalid_steps = int(max_invalid_steps)
        self.newton_max_iter = int(newton_max_iter)
        self.newton_tol = 1e-10 if newton_tol is None else float(newton_tol)
        self.tau_min = float(tau_min_m_s2)
        self.max_fb = float(max_feedback_accel_m_s2)

        def feat(name):
            return True if features is None else bool(getattr(features, name))

        self.linear_indi = feat("linear_indi")
        self.angular_indi = feat("angular_indi")
        self.jerk_ff = feat("jerk_feedforward")
        self.snap_ff = feat("snap_feedforward")
        self.newton_inversion = feat("newton_inversion")
        self.flatness_with_f_ext = feat("flatness_with_f_ext")
        self.saturation_priority = feat("saturation_priority")
        self.measured_thrust_direction = feat("measured_thrust_direction")
        self.unfiltered_rate_feedback = feat("unfiltered_rate_feedback")

        # Vehicle
        self.m = float(quad.mass_kg)
        self.J = np.asarray(quad.inertia_kg_m2, float).reshape(3, 3)
        self.G1_nominal = build_g1(quad)
        self.G1 = self.G1_nominal  # the adapted G1 with adapt_effectiveness ("Adaptive INDI")
        self.G2 = build_g2(quad)
        self.w_min = float(quad.omega_min_rad_s)
        self.w_max = float(quad.omega_max_rad_s)
        self.pwm_poly = np.asarray(quad.pwm_poly, float).reshape(3)
        self.pwm_min = float(quad.pwm_min)
        self.pwm_max = float(quad.pwm_max)
        self.w_hover = hover_speed(quad, self.g)
        # Newton residual scale s_i = sum_j |G1_ij| w_max^2
        self.res_scale = np.abs(self.G1).sum(axis=1) * self.w_max**2

        # Gains
        self.k_x = _vec(gains.k_x, 3)
        self.k_v = _vec(gains.k_v, 3)
        self.k_a = _vec(gains.k_a, 3)
        self.k_xi = _vec(gains.k_xi, 3)
        self.k_xi_dot = _vec(gains.k_xi_dot, 3)
        self.k_i_omega = float(gains.k_i_omega)

        self.filter = ReferenceButterworth2(filter_cutoff_rad_s, rate_hz, channels=10)
        self.filter_cutoff = float(filter_cutoff_rad_s)
        self.tau_m = float(quad.motor_time_constant_s)
        self.reset()

    # ----------------------------------------------------------------------------------------
    def reset(self):
        self.filter.reset()
        self.latency = ReferenceLatency()
        self.motor_delay = ReferenceDelay(self.align_periods)
        self.imu_delay = ReferenceDelay(-self.align_periods)
        self.last_feedforward = None
        self.heading = qref.ReferenceHeading()
        self.integrator = np.zeros(4)
        self.invalid_count = 0
        self.estimator = aref.ReferenceEstimator()
        self.motor_lag = aref.ReferenceMotorLag(ReferenceDelay(self.align_periods),
                                                ReferenceButterworth2(self.filter_cutoff, self.rate_hz, channels=4),
                                                self.tau_m, self.pwm_poly)
        self.G1 = self.G1_nominal
        self.last_saturated = 0
        # last valid values (defaults before any valid value)
        self.last = {
            "position": np.zeros(3),
            "velocity": np.zeros(3),
            "rotation": np.eye(3),
            "gyro": np.zeros(3),
            "accel": np.array([0.0, 0.0, -self.g]),
            "motor_speeds": np.full(4, self.w_hover),
            "reference": {
                "position": np.zeros(3),
                "velocity": np.zeros(3),
                "acceleration": np.zeros(3),
                "jerk": np.zeros(3),
                "snap": np.zeros(3),
                "yaw": 0.0,
                "yaw_rate": 0.0,
                "yaw_acc": 0.0,
            },
        }

    def pwm_of(self, w):
        c0, c1, c2 = self.pwm_poly
        return c0 + c1 * w + c2 * w * w

    # ----------------------------------------------------------------------------------------
    def _validate(self, meas, ref):
        """Input validation with hold-last-valid.  Returns (values dict, invalid mask)."""
        mask = 0
        vals = {}

        def arr(x, shape):
            return np.asarray(x, float).reshape(shape).copy()

        checks = [
            ("position", BIT_POSITION, (3,), lambda a: True),
            ("velocity", BIT_VELOCITY, (3,), lambda a: True),
            (
                "rotation",
                BIT_ROTATION,
                (3, 3),
                lambda a: np.max(np.abs(a.T @ a - np.eye(3))) <= 1e-2,
            ),
            # |.| is read element-wise, as for the motor speeds (the doc writes norms as ||.||)
            ("gyro", BIT_GYRO, (3,), lambda a: np.all(np.abs(a) <= 100.0)),
            ("accel", BIT_ACCEL, (3,), lambda a: np.all(np.abs(a) <= 1000.0)),
            ("motor_speeds", BIT_MOTORS, (4,), lambda a: np.all(np.abs(a) <= 10.0 * self.w_max)),
        ]
        for name, bit, shape, ok in checks:
            a = arr(getattr(meas, name), shape)
            if np.all(np.isfinite(a)) and ok(a):
                self.last[name] = a
            else:
                mask |= 1 << bit
            vals[name] = self.last[name].copy()

        r = {
            "position": arr(ref.position, (3,)),
            "velocity": arr(ref.velocity, (3,)),
            "acceleration": arr(ref.acceleration, (3,)),
            "jerk": arr(ref.jerk, (3,)),
            "snap": arr(ref.snap, (3,)),
            "yaw": float(ref.yaw),
            "yaw_rate": float(ref.yaw_rate),
            "yaw_acc": float(ref.yaw_acc),
        }
        if all(np.all(np.isfinite(v)) for v in r.values()):
            self.last["reference"] = r
        else:
            mask |= 1 << BIT_REFERENCE
        vals["reference"] = {
            k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in self.last["reference"].items()
        }
        return vals, mask

    # ----------------------------------------------------------------------------------------
    def _invert(self, mu_c, T_c, w_f):
        """Step 14: eq. (34) by projected Newton with the saturation priority."""
        return invert_wrench(self.quad, mu_c, T_c, w_f, self.dt_inv, newton=self.newton_inversion,
                             max_iter=self.newton_max_iter, tol=self.newton_tol,
                             prioritize=self.saturation_priority, g1=self.G1)

    # ----------------------------------------------------------------------------------------
    def _euler_law(self, ref, t_dir, bz, xi, a_ref, f_ext, om_fb):
        """Steps 7-11 (the CDC paper's ZYX law)."""
        g, m = self.g, self.m
        # 7. Eqs. (22), (23) with n = -t_c/||t_c|| (or b_z if ||t_c|| < 1e-6)
        psi_ref = float(ref["yaw"])
        phi_c, theta_c = attitude_from_thrust_vector(t_dir, psi_ref, bz)
        xi_c = np.array([phi_c, theta_c, psi_ref])

        # 8. Flatness feed-forward on the reference state, eqs. (10), (13)-(15)
        #    (with the external-force estimate of step 4 if flatness_with_f_ext)
        ff = flatness_feedforward(
            a_ref, ref["jerk"], ref["snap"], psi_ref, ref["yaw_rate"], ref["yaw_acc"], g, self.tau_min,
            f_ext_over_m=(f_ext / m) if self.flatness_with_f_ext else None,
        )
        self.last_feedforward = ff
        xi_ref_dot = ff["xi_ref_dot"] if self.jerk_ff else np.array([0.0, 0.0, ref["yaw_rate"]])
        xi_ref_ddot = ff["xi_ref_ddot"] if self.snap_ff else np.array([0.0, 0.0, ref["yaw_acc"]])

        # 9. Eq. (28); the rate feedback on the unfiltered gyro (feature unfiltered_rate_feedback)
        S = s_matrix(xi[0], xi[1])
        xi_dot_f = S @ om_fb
        e_xi = np.array([wrap_angle(d) for d in (xi_c - xi)])
        u = self.k_xi * e_xi + self.k_xi_dot * (xi_ref_dot - xi_dot_f)

        # 10. Eq. (29)
        xi_ddot_c = u + xi_ref_ddot

        # 11. Eq. (30), L_f^2 h = S_dot Omega
        sdot = s_dot(xi[0], xi[1], xi_dot_f[0], xi_dot_f[1])
        om_dot_c = s_inverse(xi[0], xi[1]) @ (xi_ddot_c - sdot @ om_fb)

        return {
            "attitude_cmd": xi_c,
            "attitude_error": e_xi,
            "xi_ref_dot": xi_ref_dot,
            "xi_ref_ddot": xi_ref_ddot,
            "omega_ref": ff["omega_ref"],
            "omega_ref_dot": ff["omega_ref_dot"],
            "angular_accel_cmd": om_dot_c,
        }

    def _quaternion_law(self, ref, R, t_dir, bz, t_ff, om_fb):
        """Steps Q7-Q11 (quaternion_reference.py)."""
        t_pure = ref["acceleration"] - self.g * E3
        b_ref = qref.body_z(t_pure, E3)
        b_dot = qref.body_z_rate(t_pure, ref["jerk"], self.tau_min)
        psi_c, psi_c_dot, psi_c_ddot = self.heading.step(b_ref, b_dot, float(ref["yaw"]), float(ref["yaw_rate"]),
                                                         float(ref["yaw_acc"]), self.dt)
        south = self.heading.south
        R_ref, om_ref, om_ref_dot, degenerate = qref.feedforward(t_ff, ref["jerk"], ref["snap"], south, psi_c,
                                                                 psi_c_dot, psi_c_ddot, self.tau_min)
        b_c = qref.body_z(t_dir, bz)
        R_c = qref._value(qref.chart_attitude(south, list(b_c), psi_c))
        p = qref.P_SOUTH if south else np.eye(3)
        twist_ok = 1.0 + (p @ b_c)[2] >= qref.MIN_ONE_PLUS_B3
        e = qref.error_angles(R, b_c, R_c, twist_ok)
        om_ff = om_ref if self.jerk_ff else np.array([0.0, 0.0, psi_c_dot])
        om_dot_ff = om_ref_dot if self.snap_ff else np.array([0.0, 0.0, psi_c_ddot])
        om_dot_c = self.k_xi * e + self.k_xi_dot * (om_ff - om_fb) + om_dot_ff
        return {
            "attitude_cmd": qref.euler_zyx(R_c),
            "attitude_error": e,
            "xi_ref_dot": np.zeros(3),
            "xi_ref_ddot": np.zeros(3),
            "omega_ref": om_ref,
            "omega_ref_dot": om_ref_dot,
            "angular_accel_cmd": om_dot_c,
        }

    # ----------------------------------------------------------------------------------------
    def step(self, measurement, reference) -> dict:
        g = self.g
        m, J = self.m, self.J
        vals, mask = self._validate(measurement, reference)
        if mask:
            self.invalid_count += 1
        else:
            self.invalid_count = 0
        failsafe = self.invalid_count >= self.max_invalid_steps

        x, v, R = vals["position"], vals["velocity"], vals["rotation"]
        w_meas = vals["motor_speeds"]
        ref = vals["reference"]

        # 0. Timing: latency compensation, then the alignment delay of the earlier signal.
        age = float(getattr(measurement, "mocap_age_s", 0.0))
        h = self.mocap_latency_s + age if math.isfinite(age) and age >= 0 else -1.0
        x, v, R, uncompensated = self.latency.step(self.dt, vals["gyro"], vals["accel"], g, x, v, R,
                                                   h, self.mocap_velocity_lag_s)
        imu_in = self.imu_delay.step(np.concatenate([vals["accel"], vals["gyro"]]))
        w_in = self.motor_delay.step(w_meas)

        # 1. Filter update (10 channels: accel 3, gyro 3, motors 4), then use the outputs.
        y, ydot = self.filter.step(np.concatenate([imu_in, w_in]))
        a_fb = y[0:3]
        om_f, om_f_dot = y[3:6], ydot[3:6]
        w_f, w_f_dot = y[6:10], ydot[6:10]
        xi = euler_from_rotation(R)
        bz = R[:, 2]

        # Adaptive INDI (doc section "Adaptive INDI"): one estimator update, then the scaled G1.
        if self.adapt_effectiveness:
            est = self.estimator
            est.step(self.G1_nominal, self.G2, J, m, w_f, w_f_dot, om_f, om_f_dot, a_fb,
                     freeze=bool(mask) or failsafe or self.last_saturated != 0)
            self.G1 = aref.scaled_g1(self.G1_nominal, est.eta, est.zeta)

        # 2. Eq. (16)
        a_f = R @ a_fb + g * E3

        # 3. Eq. (17)
        a_ref = ref["acceleration"]
        fb = self.k_x * (ref["position"] - x) + self.k_v * (ref["velocity"] - v) + self.k_a * (a_ref - a_f)
        fb_norm = float(np.linalg.norm(fb))
        if fb_norm > self.max_fb and math.isfinite(fb_norm):  # sat(): the feedback norm limit A
            fb = fb * (self.max_fb / fb_norm)
        a_c = fb + a_ref

        # 4. tau_f from row 4 of eq. (5) (row 4 of G2 is zero); eq. (18) diagnostic
        tau_f = float(self.G1[3] @ (w_f * w_f)) / m
        f_ext = m * (a_f - tau_f * bz - g * E3)

        # 5. Eq. (20) (linear INDI) or model-based thrust vector
        if self.linear_indi:
            t_c = tau_f * bz + a_c - a_f
        else:
            t_c = a_c - g * E3

        # 6. Eq. (21)
        T_c = -m * float(np.linalg.norm(t_c))

        # Direction anchored at the measured specific thrust (feature measured_thrust_direction).
        t_dir = a_fb[2] * bz + a_c - a_f if (self.linear_indi and self.measured_thrust_direction) else t_c
        psi_ref = float(ref["yaw"])
        om_fb = vals["gyro"] if self.unfiltered_rate_feedback else om_f
        t_ff = a_ref - g * E3 - ((f_ext / m) if self.flatness_with_f_ext else 0.0)
        if self.attitude == "euler":
            att = self._euler_law(ref, t_dir, bz, xi, a_ref, f_ext, om_fb)
        else:
            att = self._quaternion_law(ref, R, t_dir, bz, t_ff, om_fb)
        om_dot_c = att["angular_accel_cmd"]

        # 12. Eq. (31) (mu_f from eq. (5) with filtered motor speeds)
        mu_f = (self.G1 @ (w_f * w_f) + self.G2 @ w_f_dot)[0:3]
        gyro_term = np.cross(om_f, J @ om_f)
        mu_ext = J @ om_f_dot - mu_f + gyro_term

        # 13. Eq. (33) (angular INDI) or NDI moment
        if self.angular_indi:
            mu_c = mu_f + J @ (om_dot_c - om_f_dot)
        else:
            mu_c = J @ om_dot_c + gyro_term

        out = {
            "thrust_cmd": T_c,
            "moment_cmd": mu_c,
            "accel_cmd": a_c,
            "thrust_vector_cmd": t_c,
            **att,
            "f_ext_est": f_ext,
            "mu_ext_est": mu_ext,
            "position_est": x,
            "velocity_est": v,
            "latency_uncompensated": uncompensated,
            "invalid_inputs": mask,
            "invalid_count": self.invalid_count,
            "failsafe": failsafe,
        }

        if failsafe:
            # Failsafe command: all motors at hover speed, eq. (35) integrators frozen, eq. (34)
            # not solved (iterations 0, residual 0, not converged, no saturation/priority bits).
            w_c = np.full(4, self.w_hover)
            out.update(newton_iterations=0, newton_residual=0.0, newton_converged=False,
                       saturated_motors=0, allocation_priority=0)
        else:
            # 14. Eq. (34), projected Newton, with the saturation priority
            inv = self._invert(mu_c, T_c, w_f)
            w_c = inv["omega_c"]
            out.update(newton_iterations=inv["iterations"], newton_residual=inv["residual"],
                       newton_converged=inv["converged"], saturated_motors=inv["saturated_motors"],
                       allocation_priority=inv["allocation_priority"])

            # 15. Eq. (35) with conditional integration; omega is the unfiltered measurement
            e_w = w_c - w_meas
            zeta_u = self.pwm_of(w_c) + self.integrator
            blocked = ((zeta_u >= self.pwm_max) & (e_w > 0)) | ((zeta_u <= self.pwm_min) & (e_w < 0))
            i_new = np.where(blocked, self.integrator, self.integrator + self.k_i_omega * e_w * self.dt)
            span = self.pwm_max - self.pwm_min
            self.integrator = np.clip(i_new, -span, span)

        raw = self.pwm_of(w_c) + self.integrator
        pwm = np.clip(raw, self.pwm_min, self.pwm_max)
        pwm_sat = 0
        for i in range(4):
            if raw[i] < self.pwm_min or raw[i] > self.pwm_max:
                pwm_sat |= 1 << i

        out.update(
            motor_speed_cmd=w_c,
            pwm=pwm,
            pwm_saturated=pwm_sat,
            effectiveness_est=self.estimator.eta.copy(),
            torque_effectiveness_est=self.estimator.zeta.copy(),
        )
        if self.adapt_effectiveness:
            # "Motor time constants": after step 15, frozen as the adaptation row is (the
            # previous step's saturation, the estimator's settling as this step left it).
            self.motor_lag.step(w_f, w_f_dot, pwm, freeze=bool(mask) or failsafe or self.last_saturated != 0
                                or self.estimator.settling > 0)
            self.last_saturated = out["saturated_motors"] | pwm_sat
        out["motor_time_constant_est_s"] = self.motor_lag.tau.copy()
        return out


# --------------------------------------------------------------------------------------------
# Eq. (36) test trajectory
# --------------------------------------------------------------------------------------------
def eq36_derivative(t, k, order, r_xy=1.5, r_z=0.5):
    """order-th time derivative of the position of eq. (36).

    Uses d^n/dt^n sin(w t) = w^n sin(w t + n pi/2) and d^n/dt^n cos(w t) = w^n cos(w t + n pi/2).
    """
    n = int(order)

    def s(w):
        return w**n * math.sin(w * t + n * math.pi / 2.0)

    def c(w):
        return w**n * math.cos(w * t + n * math.pi / 2.0)

    one = 1.0 if n == 0 else 0.0
    return np.array(
        [
            r_xy * (s(k) + c(k) - c(2.0 * k)),
            r_xy * (c(k) - c(2.0 * k) + c(2.0 * k / 3.0) - one),
            r_z * (c(2.0 * k) + s(k) - one),
        ]
    )


def eq36_flat_output(t, k, yaw_rate, r_xy=1.5, r_z=0.5):
    """Flat outputs of eq. (36) at time t as a dict (FlatOutput field names)."""
    d = [eq36_derivative(t, k, n, r_xy, r_z) for n in range(5)]
    return {
        "position": d[0],
        "velocity": d[1],
        "acceleration": d[2],
        "jerk": d[3],
        "snap": d[4],
        "yaw": yaw_rate * t,
        "yaw_rate": float(yaw_rate),
        "yaw_acc": 0.0,
    }

"""Independent numpy reference of the quaternion attitude law (docs/controller-step.md, steps
Q7-Q11), written from that page and the TCST paper, not from the Rust sources.

Where the doc gives closed forms, this file derives the same quantities another way, so that a
mistake in the doc's algebra shows up as a disagreement:

* Omega_ref and its derivative (Q8): the doc's closed form is not used.  The reference attitude
  ``A_P(bz(t(h)), psi_c(h))`` is evaluated on second-order jets along the local Taylor expansion
  ``t(h) = t + j h + s h^2/2``, ``psi_c(h) = psi_c + psi_c' h + psi_c'' h^2/2``, and
  ``Omega = vee(R^T R')``, ``Omega' = vee(R'^T R' + R^T R'')`` (antisymmetric part).
* The error angles (Q10): from quaternions (the swing ``[1 + d3, -d2, d1, 0]`` normalised, the
  twist from the commanded x axis rotated back by the swing quaternion), not from the doc's
  rotation-matrix form.
"""

from __future__ import annotations

import math

import numpy as np

SWITCH_B3 = 0.5
BLEND_RAD_S = 2.0
MIN_ONE_PLUS_B3 = 1e-3
THRUST_EPS = 1e-6
P_SOUTH = np.diag([-1.0, 1.0, -1.0])
E3 = np.array([0.0, 0.0, 1.0])


class Jet:
    """f(h) = a + b h + c h^2 / 2, truncated after second order (c is the second derivative)."""

    __slots__ = ("a", "b", "c")

    def __init__(self, a, b=0.0, c=0.0):
        self.a, self.b, self.c = float(a), float(b), float(c)

    @staticmethod
    def of(x):
        return x if isinstance(x, Jet) else Jet(x)

    def __add__(self, o):
        o = Jet.of(o)
        return Jet(self.a + o.a, self.b + o.b, self.c + o.c)

    __radd__ = __add__

    def __neg__(self):
        return Jet(-self.a, -self.b, -self.c)

    def __sub__(self, o):
        return self + (-Jet.of(o))

    def __rsub__(self, o):
        return Jet.of(o) - self

    def __mul__(self, o):
        o = Jet.of(o)
        return Jet(self.a * o.a, self.a * o.b + self.b * o.a, self.a * o.c + 2.0 * self.b * o.b + self.c * o.a)

    __rmul__ = __mul__

    def inv(self):
        a, b, c = self.a, self.b, self.c
        return Jet(1.0 / a, -b / a**2, (2.0 * b * b - a * c) / a**3)

    def __truediv__(self, o):
        return self * Jet.of(o).inv()

    def __rtruediv__(self, o):
        return Jet.of(o) * self.inv()

    def sqrt(self):
        s = math.sqrt(self.a)
        return Jet(s, self.b / (2.0 * s), self.c / (2.0 * s) - self.b**2 / (4.0 * s**3))

    def sin(self):
        sa, ca = math.sin(self.a), math.cos(self.a)
        return Jet(sa, ca * self.b, ca * self.c - sa * self.b**2)

    def cos(self):
        sa, ca = math.sin(self.a), math.cos(self.a)
        return Jet(ca, -sa * self.b, -sa * self.c - ca * self.b**2)


def _tilt(b):
    """R_N(b) for a list of 3 jets (or floats), 1 + b3 guarded; returns rows of jets."""
    den = Jet.of(b[2]) + 1.0
    if den.a < MIN_ONE_PLUS_B3:
        den = Jet(MIN_ONE_PLUS_B3)
    k = 1.0 / den
    b1, b2, b3 = b
    return [[1.0 - b1 * b1 * k, -(b1 * b2) * k, b1], [-(b1 * b2) * k, 1.0 - b2 * b2 * k, b2], [-b1, -b2, b3]]


def _chart_p(south):
    return P_SOUTH if south else np.eye(3)


def chart_attitude(south, b, psi):
    """A_P(b, psi) = P R_N(P b) R_z(psi) on jets or floats; returns a 3x3 nested list."""
    p = _chart_p(south)
    bp = [sum(p[i, j] * b[j] for j in range(3)) for i in range(3)]
    m = _tilt(bp)
    cp, sp = (psi.cos(), psi.sin()) if isinstance(psi, Jet) else (math.cos(psi), math.sin(psi))
    rz = [[cp, -sp, 0.0], [sp, cp, 0.0], [0.0, 0.0, 1.0]]
    mr = [[sum(m[i][k] * rz[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    return [[sum(p[i, k] * mr[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def _value(m):
    return np.array([[Jet.of(x).a for x in row] for row in m])


def _vee(m):
    """The vector of the antisymmetric part of m ([w]x -> w)."""
    a = 0.5 * (m - m.T)
    return np.array([a[2, 1], a[0, 2], a[1, 0]])


def body_z_rate(t, j, min_norm):
    """d/dt of -t/||t|| for t' = j, from the jets of the normalisation (0 if ||t|| <= min_norm)."""
    t = np.asarray(t, float)
    n = float(np.linalg.norm(t))
    if not (math.isfinite(n) and n > min_norm):
        return np.zeros(3)
    tj = [Jet(t[i], j[i]) for i in range(3)]
    norm = (tj[0] * tj[0] + tj[1] * tj[1] + tj[2] * tj[2]).sqrt()
    return np.array([-(x / norm).b for x in tj])


def body_z(t, fallback):
    n = float(np.linalg.norm(t))
    if n > THRUST_EPS and math.isfinite(n):
        return -np.asarray(t, float) / n
    return np.asarray(fallback, float)


class ReferenceHeading:
    """Step Q7: chart, offset and blend."""

    def __init__(self):
        self.south = False
        self.o = 0.0
        self.o_dot = 0.0
        self.target = 0.0

    def _acc(self):
        w = BLEND_RAD_S
        return -2.0 * w * self.o_dot - w * w * (self.o - self.target)

    @staticmethod
    def _twist_rate(south, b, b_dot):
        """Body z rate of A_P(b(h), 0) for b(h) = b + b_dot h, by jets (not the doc's formula)."""
        a = chart_attitude(south, [Jet(b[i], b_dot[i]) for i in range(3)], 0.0)
        r0 = np.array([[Jet.of(x).a for x in row] for row in a])
        r1 = np.array([[Jet.of(x).b for x in row] for row in a])
        return float(_vee(r0.T @ r1)[2])

    def step(self, b_ref, b_dot, psi, psi_dot, psi_ddot, dt):
        if np.all(np.isfinite(b_ref)) and np.all(np.isfinite(b_dot)) and math.isfinite(psi) and math.isfinite(dt):
            # The blend over the step that ends here, on its chart; then the switch.
            self.o_dot += dt * self._acc()
            self.o += dt * self.o_dot
            to_south = (not self.south) and b_ref[2] < -SWITCH_B3
            to_north = self.south and b_ref[2] > SWITCH_B3
            if to_south or to_north:
                old = _value(chart_attitude(self.south, list(b_ref), 0.0))
                new = _value(chart_attitude(not self.south, list(b_ref), 0.0))
                # The twist between the two parametrisations, from the relative rotation.
                rel = new.T @ old
                delta = math.atan2(rel[1, 0], rel[0, 0])
                raw = self.o + delta
                wrapped = math.atan2(math.sin(raw), math.cos(raw))
                if wrapped <= -math.pi:
                    wrapped += 2.0 * math.pi
                self.target = 0.0 if to_north else self.target + delta + (wrapped - raw)
                self.o = wrapped
                # Omega_ref,z continuous: the offset rate takes up the charts' twist-rate difference.
                self.o_dot += self._twist_rate(self.south, b_ref, b_dot) - self._twist_rate(not self.south, b_ref, b_dot)
                self.south = not self.south
        return psi + self.o, psi_dot + self.o_dot, psi_ddot + self._acc()


def feedforward(t, jerk, snap, south, psi_c, psi_c_dot, psi_c_ddot, tau_min):
    """Step Q8 by jets: (R_ref, Omega_ref, Omega_ref_dot, degenerate)."""
    t = np.asarray(t, float)
    r = float(np.linalg.norm(t))
    degenerate = not (r >= tau_min)
    if r >= tau_min:
        tj = [Jet(t[i], jerk[i], snap[i]) for i in range(3)]
        norm = (tj[0] * tj[0] + tj[1] * tj[1] + tj[2] * tj[2]).sqrt()
        b = [-(x / norm) for x in tj]
    else:
        # Free-fall guard: derivatives divided by tau_min (doc, Q8), direction as bz(t).
        n = -body_z(t, E3)
        rd = n @ jerk
        nd = (jerk - n * rd) / tau_min
        rdd = nd @ jerk + n @ snap
        ndd = (snap - 2.0 * nd * rd - n * rdd) / tau_min
        b = [Jet(-n[i], -nd[i], -ndd[i]) for i in range(3)]
    p = _chart_p(south)
    degenerate |= 1.0 + (p @ np.array([x.a for x in b]))[2] < MIN_ONE_PLUS_B3
    rm = chart_attitude(south, b, Jet(psi_c, psi_c_dot, psi_c_ddot))
    r0 = np.array([[x.a for x in row] for row in rm])
    r1 = np.array([[x.b for x in row] for row in rm])
    r2 = np.array([[x.c for x in row] for row in rm])
    return r0, _vee(r0.T @ r1), _vee(r1.T @ r1 + r0.T @ r2), degenerate


def _qmul(p, q):
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return np.array([pw * qw - px * qx - py * qy - pz * qz, pw * qx + px * qw + py * qz - pz * qy,
                     pw * qy - px * qz + py * qw + pz * qx, pw * qz + px * qy - py * qx + pz * qw])


def error_angles(R, b_c, R_c, twist_ok):
    """Step Q10 from quaternions: swing rotation vector (x, y) and twist angle (z)."""
    d = R.T @ b_c
    d = d / np.linalg.norm(d) if np.linalg.norm(d) > 1e-6 else E3
    sigma = math.hypot(d[0], d[1])
    if sigma > 1e-7:
        q_s = np.array([1.0 + d[2], -d[1], d[0], 0.0])
        q_s /= np.linalg.norm(q_s)
        v = q_s[1:3]
        ang = 2.0 * math.atan2(float(np.linalg.norm(v)), q_s[0])
        e12 = ang * v / np.linalg.norm(v)
    elif d[2] > 0:
        q_s = np.array([1.0, 0.0, 0.0, 0.0])
        e12 = np.array([-d[1], d[0]])
    else:
        q_s = np.array([0.0, 1.0, 0.0, 0.0])
        e12 = np.array([math.pi, 0.0])
    e3 = 0.0
    if twist_ok and d[2] > -0.9:
        # The commanded body x axis in the current body frame, rotated back by the swing
        # (x' = q_s^-1 x q_s): what is left is a rotation about z by the twist.
        x_b = R.T @ R_c[:, 0]
        q_c = q_s * np.array([1.0, -1.0, -1.0, -1.0])
        x_p = _qmul(_qmul(q_c, np.concatenate([[0.0], x_b])), q_s)[1:]
        e3 = math.atan2(x_p[1], x_p[0])
    return np.array([e12[0], e12[1], e3])


def euler_zyx(R):
    s31 = min(1.0, max(-1.0, R[2, 0]))
    return np.array([math.atan2(R[2, 1], R[2, 2]), -math.asin(s31), math.atan2(R[1, 0], R[0, 0])])

"""Preview control of the cart-table model: the CoM trajectory that realises a ZMP reference.

Kajita et al., "Biped walking pattern generation by using preview control of zero-moment
point", ICRA 2003. The CoM moves at constant height ``z_c`` (m); along each horizontal axis
(x and y independently) the state is ``x = [c, c', c'']`` (m, m/s, m/s^2), the input the
jerk ``u = c'''`` (m/s^3), sampled every ``dt`` (s)::

    x[k+1] = A x[k] + B u[k],   A = [[1, dt, dt^2/2], [0, 1, dt], [0, 0, 1]],
                                 B = [dt^3/6, dt^2/2, dt]
    p[k]   = C x[k],            C = [1, 0, -z_c/g]        (the ZMP of the cart-table)

The controller (Katayama et al. 1985, as used by Kajita 2003, eq. 11-13)::

    u[k] = -G_i sum_{i<=k} (p[i] - p_ref[i]) - G_x x[k] - sum_{j=1..N} G_p[j] p_ref[k+j]

minimises ``sum Q_e e^2 + R u^2`` over the augmented (error integral, state increment)
system; its gains come from the discrete algebraic Riccati equation
(:func:`scipy.linalg.solve_discrete_are`). They depend only on ``dt``, ``z_c``, the preview
length and the weights, so :func:`preview_gains` caches them.

Speed: the preview sums of all samples are one matrix product; the remaining closed loop is
a stable linear time-invariant system, run as transfer functions by :func:`scipy.signal.lfilter`
(exactly the recurrence, in C) for both axes at once.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are
from scipy.signal import lfilter, ss2tf

GRAVITY = 9.81
"""m/s^2."""

PREVIEW_TIME = 1.6
"""Preview horizon (s): Kajita et al. 2003 preview 1.6 s of the reference."""

Q_ERROR = 1.0
"""Weight of the ZMP tracking error (1/m^2)."""

R_JERK = 1e-6
"""Weight of the jerk input (s^6/m^2), Kajita et al. 2003: R = 1e-6 with Q_e = 1."""


@dataclass(frozen=True, slots=True, eq=False)
class PreviewGains:
    """The preview controller of one cart-table model (see the module docstring).

    dt: control period (s). com_height: z_c (m). a (3, 3), b (3,), c (3,): the model.
    gi: integral gain. gx (3,): state feedback. gp (N,): preview gains of p_ref[k+1..k+N].
    den (5,), num_ref (3, 5), num_feed (3, 5): the closed loop as transfer functions from
    the reference and from the preview term to c, c', c'' (for :func:`scipy.signal.lfilter`).
    """

    dt: float
    com_height: float
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    gi: float
    gx: np.ndarray
    gp: np.ndarray
    den: np.ndarray
    num_ref: np.ndarray
    num_feed: np.ndarray

    @property
    def horizon(self) -> int:
        """N, the number of previewed samples."""
        return len(self.gp)


@functools.lru_cache(maxsize=32)
def preview_gains(dt: float, com_height: float, preview: float = PREVIEW_TIME,
                  q_error: float = Q_ERROR, r_jerk: float = R_JERK) -> PreviewGains:
    """The preview gains for control period ``dt`` (s), CoM height ``com_height`` (m) and a
    ``preview`` horizon (s); cached (the arrays are read-only)."""
    if dt <= 0.0 or com_height <= 0.0 or preview < dt:
        raise ValueError(f"preview gains need dt > 0, com_height > 0, preview >= dt; got "
                         f"{dt}, {com_height}, {preview}")
    a = np.array([[1.0, dt, dt * dt / 2.0], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    b = np.array([dt**3 / 6.0, dt * dt / 2.0, dt])
    c = np.array([1.0, 0.0, -com_height / GRAVITY])
    # Augmented system: [error integral; state increment].
    a_aug = np.zeros((4, 4))
    a_aug[0, 0] = 1.0
    a_aug[0, 1:] = c @ a
    a_aug[1:, 1:] = a
    b_aug = np.concatenate([[c @ b], b])[:, None]
    q_aug = np.zeros((4, 4))
    q_aug[0, 0] = q_error
    p = solve_discrete_are(a_aug, b_aug, q_aug, np.array([[r_jerk]]))
    scale = 1.0 / (r_jerk + float((b_aug.T @ p @ b_aug)[0, 0]))
    k = scale * (b_aug.T @ p @ a_aug).ravel()
    gi, gx = float(k[0]), k[1:].copy()
    closed = a_aug - b_aug @ k[None, :]
    n = round(preview / dt)
    gp = np.empty(n)
    gp[0] = -gi
    x = -closed.T @ p @ np.array([1.0, 0.0, 0.0, 0.0])
    for j in range(1, n):
        gp[j] = scale * float(b_aug[:, 0] @ x)
        x = closed.T @ x
    # Closed loop in z = [error integral up to k-1; x[k]], driven by p_ref[k] and by the
    # preview term feed[k] = sum_j gp[j-1] p_ref[k+j]: z[k+1] = m z[k] + n [p_ref[k], feed[k]].
    m = np.zeros((4, 4))
    m[0, 0], m[0, 1:] = 1.0, c
    m[1:, 0] = -gi * b
    m[1:, 1:] = a - np.outer(b, gi * c + gx)
    n_in = np.column_stack([np.concatenate([[-1.0], gi * b]), np.concatenate([[0.0], -b])])
    out = np.hstack([np.zeros((3, 1)), np.eye(3)])
    num_ref, den = ss2tf(m, n_in, out, np.zeros((3, 2)), input=0)
    num_feed, _ = ss2tf(m, n_in, out, np.zeros((3, 2)), input=1)
    for array in (a, b, c, gx, gp, den, num_ref, num_feed):
        array.setflags(write=False)
    return PreviewGains(dt, com_height, a, b, c, gi, gx, gp, den, num_ref, num_feed)


@dataclass(frozen=True, slots=True, eq=False)
class CartTableTrajectory:
    """The cart-table states every control period: (K, 2) arrays over x and y.

    com (m), com_velocity (m/s), com_acceleration (m/s^2), zmp = c - z_c/g c'' (m).
    """

    com: np.ndarray
    com_velocity: np.ndarray
    com_acceleration: np.ndarray
    zmp: np.ndarray


def preview_control(zmp_reference: np.ndarray, gains: PreviewGains,
                    initial_com: tuple[float, float] | None = None) -> CartTableTrajectory:
    """The CoM trajectory whose cart-table ZMP tracks ``zmp_reference``, (K, 2) x, y (m)
    every ``gains.dt``.

    The CoM starts at rest at ``initial_com`` (m; default the first reference point); the
    reference is held at its last value beyond its end for the preview.
    """
    absolute = np.asarray(zmp_reference, dtype=float)
    # The control law is written for a start at rest at the origin (Kajita 2003): run it in
    # coordinates relative to the start, where the truncated preview sum costs nothing.
    origin = absolute[0] if initial_com is None else np.asarray(initial_com, dtype=float)
    ref = absolute - origin
    count = len(ref)
    n = gains.horizon
    future = np.vstack([ref[1:], np.repeat(ref[-1:], n, axis=0)])
    # feed[k] = sum_{j=1..N} gp[j-1] ref[k+j], for both axes at once.
    windows = np.lib.stride_tricks.sliding_window_view(future, n, axis=0)[:count]
    feed = windows @ gains.gp
    # The closed loop (a stable 4-state linear system, poles |z| < 0.99 for HRP-2) filtered
    # in one pass per output, from rest at the origin.
    x = np.stack([lfilter(gains.num_ref[i], gains.den, ref, axis=0)
                  + lfilter(gains.num_feed[i], gains.den, feed, axis=0) for i in range(3)], axis=1)
    zmp = np.einsum("i,kij->kj", gains.c, x) + origin
    return CartTableTrajectory(x[:, 0, :] + origin, x[:, 1, :], x[:, 2, :], zmp)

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
a stable linear time-invariant system of four states, run in blocks of :data:`BLOCK` samples
(:func:`_closed_loop`): within a block its response is one product with the block's impulse
responses, and only the state at each block's start is carried from block to block. That is
the recurrence itself, regrouped, with no import of :mod:`scipy.signal` (about 1 s).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are

GRAVITY = 9.81
"""m/s^2."""

PREVIEW_TIME = 1.6
"""Preview horizon (s): Kajita et al. 2003 preview 1.6 s of the reference."""

Q_ERROR = 1.0
"""Weight of the ZMP tracking error (1/m^2)."""

R_JERK = 1e-6
"""Weight of the jerk input (s^6/m^2), Kajita et al. 2003: R = 1e-6 with Q_e = 1."""

BLOCK = 64
"""Samples per block of the closed loop's blocked response (:func:`_closed_loop`)."""


@dataclass(frozen=True, slots=True, eq=False)
class PreviewGains:
    """The preview controller of one cart-table model (see the module docstring).

    dt: control period (s). com_height: z_c (m). a (3, 3), b (3,), c (3,): the model.
    gi: integral gain. gx (3,): state feedback. gp (N,): preview gains of p_ref[k+1..k+N].
    free (L, 3, 4), forced (L, 3, L, 2), carry (4, 4), carried (4, L, 2): the closed loop's
    blocked response over ``L`` = :data:`BLOCK` samples (:func:`_block_response`).
    """

    dt: float
    com_height: float
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    gi: float
    gx: np.ndarray
    gp: np.ndarray
    free: np.ndarray
    forced: np.ndarray
    carry: np.ndarray
    carried: np.ndarray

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
    blocked = _block_response(m, n_in, out, BLOCK)
    for array in (a, b, c, gx, gp, *blocked):
        array.setflags(write=False)
    return PreviewGains(dt, com_height, a, b, c, gi, gx, gp, *blocked)


def _block_response(m: np.ndarray, n_in: np.ndarray, out: np.ndarray,
                    length: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The response over ``length`` samples of ``z[k+1] = m z[k] + n_in u[k]``,
    ``y[k] = out z[k]``: ``free`` (L, 3, 4) maps the block's first state to its outputs,
    ``forced`` (L, 3, L, 2) its inputs to its outputs (zero state), ``carry`` = m^L and
    ``carried`` (4, L, 2) map the first state and the inputs to the next block's first state."""
    powers = [np.eye(len(m))]
    for _ in range(length):
        powers.append(m @ powers[-1])
    free = np.stack([out @ powers[i] for i in range(length)])
    # y[i] = out m^i z[0] + sum_{j < i} out m^(i-1-j) n_in u[j]
    impulse = np.stack([out @ powers[i] @ n_in for i in range(length)])  # (L, 3, 2)
    forced = np.zeros((length, out.shape[0], length, n_in.shape[1]))
    for i in range(1, length):
        forced[i, :, :i, :] = impulse[i - 1::-1].transpose(1, 0, 2)
    carried = np.stack([powers[length - 1 - j] @ n_in for j in range(length)], axis=1)
    return free, forced, powers[length], carried


def _closed_loop(gains: PreviewGains, inputs: np.ndarray) -> np.ndarray:
    """The closed loop's outputs c, c', c'' (K, 3, A) from rest at the origin, for ``inputs``
    (K, 2, A): the reference and the preview term of ``A`` independent axes, each sample."""
    count, width, axes = inputs.shape
    length = gains.free.shape[0]
    blocks = -(-count // length)
    padded = np.zeros((blocks * length, width, axes))
    padded[:count] = inputs
    u = padded.reshape(blocks, length * width, axes)
    forced = gains.forced.reshape(length * gains.forced.shape[1], length * width)
    outputs = (forced @ u).reshape(blocks, length, -1, axes)        # zero-state response
    carried = gains.carried.reshape(len(gains.carry), length * width)
    pushed = carried @ u                                              # (B, 4, A)
    starts = np.empty((blocks, len(gains.carry), axes))
    state = np.zeros((len(gains.carry), axes))
    for k in range(blocks):
        starts[k] = state
        state = gains.carry @ state + pushed[k]
    outputs += np.einsum("ios,bsa->bioa", gains.free, starts)
    return outputs.reshape(blocks * length, -1, axes)[:count]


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
    # The closed loop (a stable 4-state linear system, poles |z| < 0.99 for HRP-2), from
    # rest at the origin, both axes at once.
    x = _closed_loop(gains, np.stack([ref, feed], axis=1))
    zmp = np.einsum("i,kij->kj", gains.c, x) + origin
    return CartTableTrajectory(x[:, 0, :] + origin, x[:, 1, :], x[:, 2, :], zmp)

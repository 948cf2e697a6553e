"""Rotation helpers: matrices ``world_from_x`` (3, 3), proper (det +1), right-handed.

Names follow pytransform3d: ``rotation_from_*`` builds a matrix, ``*_from_rotation`` reads
one, ``check_rotation`` / ``check_vector3`` validate, ``random_rotation`` draws one uniformly
(seeded), ``rot_z`` is the rotation about z by a heading, ``wrap_angle`` brings an angle to
[-pi, pi).
Euler angles are intrinsic ZYX (yaw, pitch, roll) in rad: ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``.
"""

from __future__ import annotations

import math

import numpy as np

_EYE3 = np.eye(3)
_EYE3.flags.writeable = False

#: Tolerance on ``R^T R - I`` and ``det R - 1`` accepted by :func:`check_rotation`.
ROTATION_TOL = 1e-6


def check_rotation(rotation: np.ndarray, name: str = "rotation") -> np.ndarray:
    """Return ``rotation`` as a float (3, 3) array; raise ``ValueError`` unless it is a rotation."""
    r = np.asarray(rotation, dtype=float)
    if r.shape != (3, 3):
        raise ValueError(f"{name} must have shape (3, 3), got {r.shape}")
    if not np.all(np.isfinite(r)):
        raise ValueError(f"{name} contains NaN or infinite values")
    err = float(np.max(np.abs(r.T @ r - np.eye(3))))
    if err > ROTATION_TOL:
        raise ValueError(f"{name} is not orthonormal (max |R^T R - I| = {err:.2g})")
    det = float(np.linalg.det(r))
    if abs(det - 1.0) > ROTATION_TOL:
        raise ValueError(f"{name} is not a proper rotation (det = {det:.6g}, expected +1)")
    return r


def check_vector3(value, name: str = "vector") -> np.ndarray:
    """Return ``value`` as a new finite float array of shape (3,); raise ``ValueError`` naming
    ``name`` otherwise."""
    try:
        v = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a numeric vector of shape (3,)") from None
    if v.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name} contains NaN or infinite values: {v.tolist()}")
    return v


def rot_z(angle: float) -> np.ndarray:
    """Rotation (3, 3) by ``angle`` rad about +z (anticlockwise seen from above)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def wrap_angle(angle: float | np.ndarray) -> float | np.ndarray:
    """Angle(s) rad wrapped to [-pi, pi) (rounding can give pi for an array element just
    below it): a float, or an array of any shape element by element. A float already in
    that range is returned as it is (the modulo would round it)."""
    if isinstance(angle, np.ndarray):
        return np.mod(angle + math.pi, 2.0 * math.pi) - math.pi
    if -math.pi <= angle < math.pi:
        return angle
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def orthonormalize(matrix: np.ndarray) -> np.ndarray:
    """Nearest rotation to a (3, 3) matrix (polar decomposition by SVD)."""
    m = np.asarray(matrix, dtype=float)
    if m.shape != (3, 3) or not np.all(np.isfinite(m)):
        raise ValueError(f"matrix must be a finite (3, 3) array, got shape {m.shape}")
    u, _, vt = np.linalg.svd(m)
    d = np.sign(np.linalg.det(u @ vt)) or 1.0
    return u @ np.diag([1.0, 1.0, d]) @ vt


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rotation_from_rotvec(rotvec: np.ndarray) -> np.ndarray:
    """Rotation of ``|rotvec|`` rad about ``rotvec`` (Rodrigues), (3,) -> (3, 3)."""
    w = np.asarray(rotvec, dtype=float)
    # Element-wise finiteness (not np.isfinite): this runs in the fitter's inner loop.
    if w.shape != (3,) or not (math.isfinite(w[0]) and math.isfinite(w[1]) and math.isfinite(w[2])):
        raise ValueError(f"rotvec must be a finite (3,) vector, got {w!r}")
    theta = float(np.sqrt(w @ w))
    k = _skew(w)
    if theta < 1e-8:  # second-order series: exact to rounding for tiny angles
        return _EYE3 + k + 0.5 * (k @ k)
    return _EYE3 + (np.sin(theta) / theta) * k + ((1 - np.cos(theta)) / theta**2) * (k @ k)


def right_jacobian(w: np.ndarray) -> np.ndarray:
    """SO(3) right Jacobian (3, 3) at rotation vector ``w`` (3,):
    ``exp(w + dw) = exp(w) exp(J_r(w) dw)`` to first order (the fitter's rotation derivative)."""
    th = float(np.sqrt(w @ w))  # np.linalg.norm's value, without its overhead
    k = _skew(w)
    if th < 1e-6:
        return _EYE3 - 0.5 * k + (k @ k) / 6.0
    return _EYE3 - (1 - math.cos(th)) / th**2 * k + (th - math.sin(th)) / th**3 * (k @ k)


def rotvec_from_rotation(rotation: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) rad of a rotation matrix (inverse of :func:`rotation_from_rotvec`)."""
    r = check_rotation(rotation)
    cos = np.clip((np.trace(r) - 1.0) / 2.0, -1.0, 1.0)
    theta = float(np.arccos(cos))
    v = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if theta < 1e-6:
        return 0.5 * v
    if np.pi - theta < 1e-4:  # near pi: axis from the symmetric part
        b = (r + np.eye(3)) / 2.0
        axis = b[int(np.argmax(np.diag(b)))]
        axis = axis / np.linalg.norm(axis)
        if axis @ v < 0:
            axis = -axis
        return theta * axis
    return theta / (2.0 * np.sin(theta)) * v


def rotation_from_euler(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (intrinsic ZYX), angles in rad."""
    cy, sy = np.cos(yaw), np.sin(yaw)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cr, sr = np.cos(roll), np.sin(roll)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def euler_from_rotation(rotation: np.ndarray) -> tuple[float, float, float]:
    """(yaw, pitch, roll) rad of a rotation, inverse of :func:`rotation_from_euler`.

    At gimbal lock (pitch = ±pi/2) roll is set to 0 and yaw carries the whole rotation.
    """
    r = check_rotation(rotation)
    pitch = float(np.arcsin(np.clip(-r[2, 0], -1.0, 1.0)))
    if abs(r[2, 0]) < 1.0 - 1e-9:
        yaw = float(np.arctan2(r[1, 0], r[0, 0]))
        roll = float(np.arctan2(r[2, 1], r[2, 2]))
    else:
        roll = 0.0
        yaw = float(np.arctan2(-r[0, 1], r[1, 1]))
    return yaw, pitch, roll


def rotation_from_axis(axis: np.ndarray) -> np.ndarray:
    """Minimal rotation taking +z to the unit vector along ``axis`` (3,); columns x, y, axis."""
    a = np.asarray(axis, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"axis must be a finite (3,) vector, got {a!r}")
    n = float(np.linalg.norm(a))
    if n < 1e-12:
        raise ValueError("axis has zero length")
    a = a / n
    c = float(a[2])  # a . z
    if c < -1.0 + 1e-12:  # antiparallel: half turn about x
        return np.diag([1.0, -1.0, -1.0])
    k = _skew((-a[1], a[0], 0.0))  # skew of z x a
    return _EYE3 + k + (k @ k) / (1.0 + c)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """Uniformly distributed rotation (from a normalised Gaussian quaternion)."""
    q = rng.standard_normal(4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )

"""Rotations for the navigation filter (``flightsim.ekf``): the skew matrix, Exp and Log of SO(3)
(Rodrigues), and the rotation of ZYX Euler angles (FLU body → ENU, as ``flightsim.vehicle.State``
gives them)."""

from __future__ import annotations

import math

import numpy as np


def skew(a) -> np.ndarray:
    x, y, z = a
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def exp9(x: float, y: float, z: float) -> tuple[float, ...]:
    """Exp of the rotation vector (x, y, z), its matrix row by row (Rodrigues; below 0.03 rad
    sin(t)/t and (1 − cos t)/t² from their series to t⁶, exact to rounding there)."""
    t2 = x * x + y * y + z * z
    if t2 < 1e-3:
        a = 1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0))
        b = 0.5 - t2 / 24.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0))
    else:
        t = math.sqrt(t2)
        a, b = math.sin(t) / t, (1.0 - math.cos(t)) / t2
    bxy, bxz, byz, ax, ay, az = b * x * y, b * x * z, b * y * z, a * x, a * y, a * z
    return (
        1.0 - b * (y * y + z * z), bxy - az, bxz + ay,
        bxy + az, 1.0 - b * (x * x + z * z), byz - ax,
        bxz - ay, byz + ax, 1.0 - b * (x * x + y * y),
    )  # fmt: skip


def exp_so3(phi) -> np.ndarray:
    """The rotation matrix of the rotation vector ``phi`` (Rodrigues)."""
    return np.array(exp9(float(phi[0]), float(phi[1]), float(phi[2]))).reshape(3, 3)


def log_so3(R: np.ndarray) -> np.ndarray:
    """The rotation vector of the rotation matrix ``R``."""
    c = min(max((np.trace(R) - 1.0) / 2.0, -1.0), 1.0)
    t = math.acos(c)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if t < 1e-6:
        return 0.5 * w
    return w * (t / (2.0 * math.sin(t)))


def euler_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R (FLU body → ENU) of ZYX Euler angles."""
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    )  # fmt: skip
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )

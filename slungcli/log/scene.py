"""The 3D scene's geometry: the quadrotor, rotors, load sphere, cable, wind arrow, and the
reference path simplified for the viewer (display only: the exact values are on /sample).
`visual.py` turns it into Foxglove messages.
"""

from __future__ import annotations

import numpy as np

# Scene geometry (m). Arm span: rotor centres 0.5 m apart across the diagonal.
ARM_SPAN_M = 0.5
BODY_SIZE_M = (0.22, 0.22, 0.05)
ROTOR_DIAMETER_M = 0.2
ROTOR_THICKNESS_M = 0.012
LOAD_RADIUS_M = 0.08
CABLE_THICKNESS_M = 0.01
PATH_THICKNESS_M = 0.02
POINT_RADIUS_M = 0.06
# The scene's copy of the reference path (see _scene_path).
SCENE_PATH_TOLERANCE_M = 0.01
MAX_SCENE_PATH_POINTS = 200


def _simplify(path: np.ndarray, tolerance_m: float) -> np.ndarray:
    """Ramer-Douglas-Peucker: a subset of the points of `path` (the ends always) such that every
    dropped point lies within tolerance_m (m) of the chord that replaces it."""
    n = path.shape[0]
    if n <= 2:
        return path
    keep = np.zeros(n, dtype=bool)
    keep[[0, n - 1]] = True
    stack = [(0, n - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        chord = path[b] - path[a]
        rel = path[a + 1 : b] - path[a]
        length = float(np.linalg.norm(chord))
        if length > 0.0:
            dist = np.linalg.norm(np.cross(rel, chord / length), axis=1)
        else:
            dist = np.linalg.norm(rel, axis=1)
        k = int(np.argmax(dist))
        if dist[k] > tolerance_m:
            keep[a + 1 + k] = True
            stack += [(a, a + 1 + k), (a + 1 + k, b)]
    return path[keep]


def _scene_path(path: np.ndarray) -> np.ndarray:
    """The polyline drawn on /scene/static: display geometry, not data.

    The path simplified to SCENE_PATH_TOLERANCE_M (a straight leg keeps only its ends), evenly
    subsampled beyond MAX_SCENE_PATH_POINTS, rounded to 1 mm (the line is 2 cm thick). The
    slung.scene metadata keeps the path exactly.
    """
    path = _simplify(path, SCENE_PATH_TOLERANCE_M)
    if path.shape[0] > MAX_SCENE_PATH_POINTS:
        keep = np.linspace(0, path.shape[0] - 1, MAX_SCENE_PATH_POINTS).round().astype(int)
        path = path[np.unique(keep)]
    return np.round(path, 3)


# ----------------------------------------------------------------- real flight (issue 10)
# Display geometry of the hybrid cable and the wind, per sample (the values are data for the
# viewer only: the exact values are on /cable and /wind).
# the hybrid cable is a polyline: straight when taut, a V of the cable's length when slack (three
# points: each message of /scene is sent at the log rate, and every point costs ~60 bytes)
CABLE_POINTS = 3
TAUT_COLOR = (0.1, 0.1, 0.1, 1.0)  # as the taut-only cable
SLACK_COLOR = (0.95, 0.45, 0.05, 1.0)  # orange: the bodies fly freely, closer than l
WIND_ARROW_M_PER_MPS = 0.1  # arrow length per unit wind speed (a 10 m/s wind: 1 m)
WIND_SHAFT_DIAMETER_M = 0.02
WIND_HEAD_LENGTH_M = 0.08
WIND_HEAD_DIAMETER_M = 0.05
WIND_COLOR = (0.2, 0.55, 0.95, 0.9)


def cable_polyline(quad_p: np.ndarray, load_p: np.ndarray, taut: np.ndarray,
                   length_m: float) -> np.ndarray:
    """(n, CABLE_POINTS, 3): the cable from the quadrotor to the load; where slack, a V of arc
    length length_m hanging below the chord (its middle h = sqrt((l/2)^2 - (d/2)^2) off the chord),
    where taut, the straight chord."""
    chord = load_p - quad_p
    d = np.linalg.norm(chord, axis=1)
    u = chord / np.where(d > 0.0, d, 1.0)[:, None]
    down = np.array([0.0, 0.0, -1.0])
    perp = down - (u @ down)[:, None] * u
    norm = np.linalg.norm(perp, axis=1)
    # a vertical chord: sag sideways along x (display only)
    perp = np.where(norm[:, None] > 1e-6, perp / np.where(norm > 1e-6, norm, 1.0)[:, None],
                    np.array([1.0, 0.0, 0.0]))
    sag = np.where(np.asarray(taut) != 0.0, 0.0,
                   np.sqrt(np.maximum(0.25 * (length_m * length_m - d * d), 0.0)))
    s = np.linspace(0.0, 1.0, CABLE_POINTS)
    bend = 1.0 - np.abs(2.0 * s - 1.0)  # 0 at the ends, 1 in the middle
    return (quad_p[:, None, :] + s[None, :, None] * chord[:, None, :]
            + (sag[:, None] * bend)[:, :, None] * perp[:, None, :])


def wind_arrow(wind_mps: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(shaft length (n,), head length (n,), orientation (n, 4) x, y, z, w) of an arrow along
    the wind (a Foxglove arrow points along its pose's +x). The rotation from e_x to the unit
    vector b is q = (1 + b_x, e_x x b) normalised, e_x x b = (0, -b_z, b_y); for b = -e_x
    (where that vanishes) a half turn about z. No wind: a zero-length arrow."""
    speed = np.linalg.norm(wind_mps, axis=1)
    b = wind_mps / np.where(speed > 0.0, speed, 1.0)[:, None]
    q = np.column_stack([np.zeros_like(speed), -b[:, 2], b[:, 1], 1.0 + b[:, 0]])
    qn = np.linalg.norm(q, axis=1)
    flip = qn < 1e-9
    q = np.where(flip[:, None], np.array([0.0, 0.0, 1.0, 0.0]),
                 q / np.where(flip, 1.0, qn)[:, None])
    q = np.where((speed > 0.0)[:, None], q, np.array([0.0, 0.0, 0.0, 1.0]))
    shaft = speed * WIND_ARROW_M_PER_MPS
    head = np.where(speed > 0.0, WIND_HEAD_LENGTH_M, 0.0)
    return shaft, head, q

"""What the vehicle carries and does: cable tension and slack, thrust, torque, attitude, effort."""

from __future__ import annotations

import numpy as np

from slungcli.analysis.signals import _trapezoid, time_above, time_below
from slungcli.log.record import RunRecord

# ---------------------------------------------------------------------------------------------
# Cable tension, thrust, attitude, effort


def tension_slack(record: RunRecord) -> tuple[float, int]:
    """Total time (s) with tension <= 0 and the number of slack intervals."""
    return time_below(record.time_s, record.tension_n, 0.0)


def static_tension_n(load_mass_kg: float, gravity_mps2: float) -> float:
    """Tension m_l g of a load hanging at rest, N."""
    return load_mass_kg * gravity_mps2


def hover_thrust_n(quad_mass_kg: float, load_mass_kg: float, gravity_mps2: float) -> float:
    """Thrust (m_q + m_l) g that holds the vehicle and its load in hover, N."""
    return (quad_mass_kg + load_mass_kg) * gravity_mps2


def has_rotors(record: RunRecord) -> bool:
    """The run carries the rotors' output (/motors): the plant's thrust and torque are theirs,
    not the command."""
    return record.n_samples > 0 and record.rotor_thrust_n.shape[0] == record.n_samples


def applied_thrust_n(record: RunRecord) -> np.ndarray:
    """The thrust the plant gets at each sample: the rotors' output, else the command."""
    return record.rotor_thrust_n if has_rotors(record) else record.thrust_n


def applied_thrust_range_n(record: RunRecord) -> tuple[float, float] | None:
    """(smallest, largest) thrust the plant gets: with rotors their output at the logged
    samples (the motor lag smooths it over a sample), else the command at every integration
    step (the paper's model applies it as asked)."""
    if record.n_samples == 0:
        return None
    if has_rotors(record):
        return float(np.min(record.rotor_thrust_n)), float(np.max(record.rotor_thrust_n))
    return (float(np.min(record.extreme("thrust_min_n"))),
            float(np.max(record.extreme("thrust_max_n"))))


def command_thrust_max_n(record: RunRecord) -> float | None:
    """Largest commanded thrust |f^n| (/control.thrust_n) over every integration step, N."""
    if record.n_samples == 0:
        return None
    return float(np.max(record.extreme("thrust_max_n")))


def torque_peak_nm(record: RunRecord) -> float | None:
    """Largest norm of the torque the plant gets, N m: with rotors their output at the logged
    samples, else the command at every integration step."""
    if record.n_samples == 0:
        return None
    if has_rotors(record):
        return float(np.max(np.linalg.norm(record.rotor_torque_nm, axis=1)))
    return float(np.max(record.extreme("torque_max_nm")))


def command_torque_peak_nm(record: RunRecord) -> float | None:
    """Largest norm of the commanded torque (/control.torque) over every integration step."""
    if record.n_samples == 0:
        return None
    return float(np.max(record.extreme("torque_max_nm")))


def inverted_time_s(record: RunRecord) -> float:
    """Total time (s) with tilt > 90 deg (thrust pointing downward)."""
    return time_above(record.time_s, record.tilt_deg, 90.0)[0]


def thrust_impulse_ns(record: RunRecord) -> float:
    """Integral of thrust over the run (trapezoid), N s."""
    return _trapezoid(record.thrust_n, record.time_s)

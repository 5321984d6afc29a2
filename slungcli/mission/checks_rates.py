"""The checks of a mission's rates: the log's, the display's and the controller's divide the
step rate, and the sensor delay is a whole number of steps (part of `checks.OTHER_CHECKS`)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from slungcli.mission.schema import MAX_DELAY_STEPS, _fmt_num

if TYPE_CHECKING:
    from slungcli.mission.checks import _Draft

__all__ = ["delay_steps", "steps_per_sample", "visual_stride"]


def steps_per_sample(dt_s: float, log_rate_hz: float) -> int | None:
    """Integration steps per logged sample, or None when the log rate does not divide the step
    rate (within 1e-6 relative)."""
    ratio = 1.0 / (dt_s * log_rate_hz)
    stride = round(ratio)
    if stride < 1 or abs(ratio - stride) > 1e-6 * ratio:
        return None
    return stride


def _check_log_rate(d: _Draft) -> None:
    dt, rate = d.sim["dt_s"], d.sim["log_rate_hz"]
    if rate * dt > 1.0 + 1e-9:
        raise d.fail("sim.log_rate_hz", f"must be at most the step rate 1/dt_s = 1 / sim.dt_s "
                     f"= {_fmt_num(1.0 / dt)} Hz (sim.dt_s {_fmt_num(dt)} s), got "
                     f"{_fmt_num(rate)} Hz")
    if steps_per_sample(dt, rate) is None:
        raise d.fail("sim.log_rate_hz", f"must divide the step rate 1 / sim.dt_s: "
                     f"1 / (sim.dt_s * sim.log_rate_hz) = {1.0 / (dt * rate):.6g} steps per "
                     f"sample is not a whole number (sim.dt_s {_fmt_num(dt)} s, "
                     f"sim.log_rate_hz {_fmt_num(rate)} Hz)")


DEFAULT_VISUAL_RATE_HZ = 25.0


def visual_stride(log_rate_hz: float, visual_rate_hz: float | None) -> int:
    """Log samples per /tf and /scene message: log rate / display rate (the display rate's
    default: the largest rate up to DEFAULT_VISUAL_RATE_HZ that divides the log rate)."""
    if visual_rate_hz is None:
        return max(1, math.ceil(log_rate_hz / DEFAULT_VISUAL_RATE_HZ - 1e-9))
    return max(1, round(log_rate_hz / visual_rate_hz))


def _check_visual_rate(d: _Draft) -> None:
    rate, log = d.sim.get("visual_rate_hz"), d.sim["log_rate_hz"]
    if rate is None:
        return
    ratio = log / rate
    if rate > log * (1 + 1e-9) or abs(ratio - round(ratio)) > 1e-6 * ratio:
        raise d.fail("sim.visual_rate_hz", f"must be at most sim.log_rate_hz "
                     f"({_fmt_num(log)} Hz) and divide it (a whole number of samples per "
                     f"displayed one), got {_fmt_num(rate)} Hz")


def _check_controller_rate(d: _Draft) -> None:
    rate, dt = d.controller.rate_hz, d.sim["dt_s"]
    if rate is None:
        return
    if rate * dt > 1.0 + 1e-9:
        raise d.fail("controller.rate_hz", f"must be at most the step rate 1 / sim.dt_s = "
                     f"{_fmt_num(1.0 / dt)} Hz (sim.dt_s {_fmt_num(dt)} s), got "
                     f"{_fmt_num(rate)} Hz")
    # the same rule as the log rate: the controller updates on a step boundary
    if steps_per_sample(dt, rate) is None:
        raise d.fail("controller.rate_hz", f"must divide the step rate 1 / sim.dt_s: "
                     f"1 / (sim.dt_s * controller.rate_hz) = {1.0 / (dt * rate):.6g} steps per "
                     f"update is not a whole number (sim.dt_s {_fmt_num(dt)} s, "
                     f"controller.rate_hz {_fmt_num(rate)} Hz)")


def delay_steps(dt_s: float, delay_s: float) -> int | None:
    """The sensor delay in integration steps, or None when it is not a whole number of steps
    (within 1e-6 relative, as `steps_per_sample`)."""
    ratio = delay_s / dt_s
    steps = round(ratio)
    if abs(ratio - steps) > 1e-6 * ratio:
        return None
    return steps


def _check_sensor_delay(d: _Draft) -> None:
    if d.sensors is None:
        return
    dt, delay = d.sim["dt_s"], d.sensors.delay_s
    steps = delay_steps(dt, delay)
    if steps is None:
        raise d.fail("sensors.delay_s", f"must be a whole number of integration steps: "
                     f"sensors.delay_s / sim.dt_s = {delay / dt:.6g} (sensors.delay_s "
                     f"{_fmt_num(delay)} s, sim.dt_s {_fmt_num(dt)} s)")
    if steps > MAX_DELAY_STEPS:
        raise d.fail("sensors.delay_s", f"{_fmt_num(delay)} s is {_fmt_num(steps)} steps of "
                     f"sim.dt_s = {_fmt_num(dt)} s (allowed: at most "
                     f"{_fmt_num(MAX_DELAY_STEPS)} steps)")

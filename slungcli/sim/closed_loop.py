"""The closed-loop run: `run_loop` (the whole run record in memory, a SimResult; the API's
`slung.simulate` wraps it in a Run) and `run_loop_to_file` (streamed to the log chunk by chunk),
the integrator chosen by the mission.

RK4 (default): fixed step dt, the controller evaluated once per step from the state at the step's
start and held over the step, as a digital controller would be; after each step |r| = |q| = 1 and
w . r = 0 are restored. DOP853 (reference, sim/dop853.py): the same system, the controller
updated and held per step in the same way, integrated between updates with the 8th-order
Dormand-Prince formulas to 1e-12, so that RK4 differs from it by its truncation error alone.

The RK4 loop `rk4_run` (sim/rk4.py) is the reference; `kernel.rk4_run` runs its C port (built at
install) or, without it, that Python. It runs in chunks, so a progress bar can follow it and Ctrl-C
is honoured between chunks.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from slungcli.log.record import Event, RunRecord
from slungcli.mission import Mission
from slungcli.sim import kernel
from slungcli.sim.control import N_CONTROL
from slungcli.sim.events import _divergence, _Outcome
from slungcli.sim.flight import (
    L_ENERGY_LOST,
    L_SATURATED_S,
    L_SLACK_S,
    L_SLACK_STARTS,
    L_SNAP_IMPULSE_MAX,
    L_SPEED_MAX,
    N_FLIGHT_LOG,
)
from slungcli.sim.model import (
    N_STATE,
    RAD_TO_DEG,
)
from slungcli.sim.rk4 import (
    C_EVENTS,
    C_LOGGED,
    C_STATUS,
    C_STEP,
    CRASH_BODIES,
    N_EXTREMES,
    ST_RUNNING,
    X_LOAD_SPEED_MAX,
    X_QUAD_SPEED_MAX,
    X_SWING_MAX,
    X_TENSION_MAX,
    X_TENSION_MIN,
    X_THRUST_MAX,
    X_THRUST_MIN,
    X_TILT_MAX,
    X_TORQUE_MAX,
    _clip_unit,
    loop_buffers,
)
from slungcli.sim.setup import _Setup


@dataclass(frozen=True)
class SimResult:
    record: RunRecord  # run_loop(): every sample; run_loop_to_file(): events and metadata only
    status: str  # "ok" | "diverged" | "crashed"
    warnings: tuple[str, ...]
    divergence: str = ""
    simulated_s: float = 0.0
    waypoint_arrivals_s: tuple[float, ...] = ()
    log_bytes: int = 0  # run_loop_to_file(): the size of the log written


def _run_chunks(setup: _Setup, chunk_steps: int, progress: Callable[[float], None] | None,
                outcome: _Outcome) -> Iterator[tuple[tuple, list[Event]]]:
    """The run, chunk by chunk: yields ((k0, log_x, log_u, log_ref, log_phase, log_tension,
    log_extremes),
    events) with the samples k0, k0 + 1, ... of the chunk and the events up to it, in time
    order; the last item has no samples and the events of the end (divergence, intervals open
    at the end). Memory: one chunk."""
    messages = setup.messages
    first = list(setup.events)
    # Each chunk's events: its kernel events, then those of a known time it reached, sorted
    # (stably) by time; the chunks' time windows follow each other, so the whole list is in
    # time order, the same for any chunking.
    if setup.mission.sim.integrator == "dop853":
        # the reference integrator is not streamed: it holds the whole run
        from slungcli.sim.dop853 import run_dop853

        n_log = setup.n_steps // setup.stride + 1
        run = run_dop853(setup.x, setup.p, setup.dt, setup.n_steps, setup.stride, setup.mode,
                         setup.table_rows(0, setup.n_steps + 1), setup.tolerances, n_log,
                         progress, flight=setup.flight)
        *samples, kernel_events, status, last = run
        outcome.status_code, outcome.last_step = status, last
        events = first + messages.kernel(kernel_events) + messages.scheduled(last)
        yield (0, *samples), _by_time(events)
    else:
        chunks = _run_rk4(setup, chunk_steps, progress, outcome)
        for k, (samples, kernel_events, reached) in enumerate(chunks):
            events = (first if k == 0 else []) + messages.kernel(kernel_events)
            yield samples, _by_time(events + messages.scheduled(reached))
    yield (), _by_time(messages.end(outcome))


def _by_time(events: list[Event]) -> list[Event]:
    """In time order, each time in whole nanoseconds as the log keeps it (so that a run's
    events read back from its log are these, bit for bit)."""
    import dataclasses

    return sorted((dataclasses.replace(e, time_s=round(e.time_s * 1e9) / 1e9)
                   for e in events), key=lambda e: e.time_s)


def _run_rk4(setup: _Setup, chunk_steps: int, progress: Callable[[float], None] | None,
             outcome: _Outcome):
    """Integrate in chunks of about chunk_steps steps (a whole number of log strides); yields
    ((k0, log_x, ..., log_extremes), kernel event rows (absolute step, code, value), last step
    reached).

    Each chunk runs the kernel on a step range renumbered from 0 (the reference table then starts
    at the chunk's first step, and the log arrays at its first sample), so nothing grows with
    the flight time; the bits are those of one call over the whole run. A chunk's first step is
    the last of the sample it logs: the extremes of that sample's other steps, taken in the
    chunk before, are merged into its row (sqrt and acos are monotonic, so merging converted
    values gives the same bits as converting the merged ones)."""
    stride, n_steps, dt = setup.stride, setup.n_steps, setup.dt
    per = max(1, -(-chunk_steps // stride)) * stride
    n_log = per // stride + 1
    (log_x, log_u, log_ref, log_phase, log_tension, log_extremes, events,
     carry) = loop_buffers(n_log)
    inputs = setup.flight
    x = setup.x.copy() if inputs is None else inputs.x.copy()
    pending = None  # the running extremes of the sample a chunk ended inside
    pending_flight = None
    start = 0
    while start <= n_steps:
        end = min(start + per, n_steps + 1)
        table = setup.table_rows(start, end)
        carry[C_LOGGED] = 0
        carry[C_EVENTS] = 0
        flight = None if inputs is None else inputs.chunk(start, end, n_log)
        kernel.rk4_run(x, setup.p, dt, 0, end - start, n_steps - start, stride, setup.mode,
                       table, setup.tolerances, carry, log_x, log_u, log_ref, log_phase,
                       log_tension, log_extremes, events, flight=flight)
        n = int(carry[C_LOGGED])
        if pending is not None and n > 0:
            _merge_extremes(log_extremes[0], pending)
            if flight is not None:
                _merge_flight(flight.log_flight[0], pending_flight)
        pending = log_extremes[n].copy() if stride > 1 and n < n_log else None
        if flight is not None and pending is not None:
            pending_flight = flight.log_flight[n].copy()
        rows = events[: int(carry[C_EVENTS])].copy()
        rows[:, 0] += start
        reached = int(carry[C_STEP]) + start
        outcome.status_code, outcome.last_step = int(carry[C_STATUS]), reached
        samples = (start // stride, log_x[:n].copy(), log_u[:n].copy(), log_ref[:n].copy(),
                   log_phase[:n].copy(), log_tension[:n].copy(), log_extremes[:n].copy())
        if flight is not None:
            samples = (*samples, flight.log_flight[:n].copy())
        yield samples, rows, reached
        if carry[C_STATUS] != ST_RUNNING:
            break
        if progress is not None:
            progress(_SETUP_SHARE + _RUN_SHARE * min(1.0, end / (n_steps + 1)))
        start = end


def _merge_extremes(row: np.ndarray, running: np.ndarray) -> None:
    """Merge a sample's running extremes (rk4_run's cheap form: |v|^2, cos tilt, -r3) into its
    logged row (converted: |v|, degrees)."""
    row[X_TENSION_MIN] = min(row[X_TENSION_MIN], running[X_TENSION_MIN])
    row[X_TENSION_MAX] = max(row[X_TENSION_MAX], running[X_TENSION_MAX])
    row[X_THRUST_MIN] = min(row[X_THRUST_MIN], running[X_THRUST_MIN])
    row[X_THRUST_MAX] = max(row[X_THRUST_MAX], running[X_THRUST_MAX])
    row[X_TORQUE_MAX] = max(row[X_TORQUE_MAX], math.sqrt(running[X_TORQUE_MAX]))
    for col in (X_TILT_MAX, X_SWING_MAX):
        row[col] = max(row[col], math.acos(_clip_unit(running[col])) * RAD_TO_DEG)
    for col in (X_LOAD_SPEED_MAX, X_QUAD_SPEED_MAX):
        row[col] = max(row[col], math.sqrt(running[col]))


def _merge_flight(row: np.ndarray, running: np.ndarray) -> None:
    """Merge a sample's running flight sums and maxima (L_*) into its logged row."""
    for col in (L_SLACK_S, L_SLACK_STARTS, L_ENERGY_LOST, L_SATURATED_S):
        row[col] = row[col] + running[col]
    for col in (L_SNAP_IMPULSE_MAX, L_SPEED_MAX):
        row[col] = max(row[col], running[col])


# progress: set-up, integration (with the writing, when streamed), the end of the file
_SETUP_SHARE, _RUN_SHARE = 0.02, 0.96


def run_loop(mission: Mission, progress: Callable[[float], None] | None = None,
             mission_yaml: str = "", chunk_steps: int = 20000,
             extra_events: tuple[Event, ...] = ()) -> SimResult:
    """Run the mission's closed loop with its integrator; `progress(fraction)` is called as it goes.

    Deterministic: the same mission gives the same numbers, bit for bit, whatever chunk_steps.
    The whole run is kept in memory (see run_loop_to_file for a log of any length).
    """
    setup = _Setup(mission, extra_events)
    if progress is not None:
        progress(_SETUP_SHARE)
    outcome = _Outcome()
    parts: list[tuple] = []
    events: list[Event] = []
    for samples, chunk_events in _run_chunks(setup, chunk_steps, progress, outcome):
        if samples:
            parts.append(samples)
        events += chunk_events
    k0 = parts[0][0] if parts else 0
    width = len(parts[0]) if parts else 7
    arrays = [np.concatenate([part[j] for part in parts]) for j in range(1, width)] if parts \
        else _empty(setup)
    status, divergence, simulated, warnings, arrivals = _summary(setup, outcome)
    record = setup.record(k0, *arrays, events=tuple(events),
                          metadata=setup.metadata(status, simulated, warnings),
                          mission_yaml=mission_yaml)
    if progress is not None:
        progress(1.0)
    return SimResult(record, status, warnings, divergence, simulated, arrivals)


def run_loop_to_file(mission: Mission, path: str | Path,
                     progress: Callable[[float], None] | None = None, mission_yaml: str = "",
                     chunk_steps: int = 20000, extra_events: tuple[Event, ...] = ()
                     ) -> SimResult:
    """run_loop(), writing the log to `path` as the run goes: memory does not grow with the
    flight time. The file is written as `.NAME.XXXX.part` in its folder and renamed when
    complete; on any exception (Ctrl-C included) the part file is deleted and nothing is left.
    The bytes are those of `encode_run(run_loop(mission).record)`. The result's record
    holds the events and metadata, no samples. Raises OSError when the file cannot be written.
    """
    from slungcli.log.atomic import atomic_output
    from slungcli.log.writer import LogWriter

    setup = _Setup(mission, extra_events)
    if progress is not None:
        progress(_SETUP_SHARE)
    outcome = _Outcome()
    events: list[Event] = []
    with atomic_output(path) as handle:
        writer = LogWriter(handle, setup.phase_names, setup.path_pts, setup.marks,
                           setup.cable_length_m, features=setup.features(),
                           visual_stride=setup.visual_stride)
        try:
            for samples, chunk_events in _run_chunks(setup, chunk_steps, progress, outcome):
                writer.add(setup.record(*samples) if samples else None, chunk_events)
                events += chunk_events
            status, divergence, simulated, warnings, arrivals = _summary(setup, outcome)
            metadata = setup.metadata(status, simulated, warnings)
            size = writer.finish(metadata, mission_yaml, mission.to_json())
        finally:
            writer.close()
    if progress is not None:
        progress(1.0)
    record = setup.record(0, *_empty(setup), events=tuple(events), metadata=metadata,
                          mission_yaml=mission_yaml)
    return SimResult(record, status, warnings, divergence, simulated, arrivals, size)


def _empty(setup: _Setup) -> list[np.ndarray]:
    """The sample arrays of a record with no samples."""
    arrays = [np.zeros((0, N_STATE)), np.zeros((0, N_CONTROL)), np.zeros((0, 9)),
              np.zeros(0, np.int64), np.zeros(0), np.zeros((0, N_EXTREMES))]
    if setup.flight is not None:
        arrays.append(np.zeros((0, N_FLIGHT_LOG)))
    return arrays


def _summary(setup: _Setup, outcome: _Outcome):
    """(status, divergence message, simulated s, warnings, waypoint arrival times) at the end."""
    status = ("ok" if outcome.status_code == ST_RUNNING else
              "crashed" if outcome.status_code in CRASH_BODIES else "diverged")
    simulated = outcome.last_step * setup.dt
    divergence = _divergence(outcome, setup.dt) if status != "ok" else ""
    warnings = [*setup.warnings, *setup.messages.warnings()]
    if divergence:
        warnings.append(divergence)
    return status, divergence, simulated, tuple(warnings), tuple(setup.messages.arrivals)

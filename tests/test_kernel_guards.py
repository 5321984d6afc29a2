"""Every integer and array handed to the C kernel is checked first (issue 8, B.2): a bad one is
a ValueError naming it, never an out-of-bounds write in C."""

from __future__ import annotations

import numpy as np
import pytest

from slungcli.sim import kernel
from slungcli.sim.control import N_CONTROL
from slungcli.sim.model import N_PARAMS, N_STATE

pytestmark = pytest.mark.fallback


def args(n_steps: int = 10, stride: int = 5, n_log: int | None = None, **changes) -> dict:
    n_log = n_steps // stride + 1 if n_log is None else n_log  # for the valid n_steps
    x = np.zeros(N_STATE)
    x[2], x[8], x[12] = 2.0, -1.0, 1.0
    p = np.zeros(N_PARAMS)
    p[:7] = 1.0, 0.146, 0.65, 9.81, 0.04352, 0.04352, 0.07072
    a = dict(x=x, p=p, dt=0.001, step_start=0, step_end=n_steps + 1, n_steps=n_steps,
             log_every=stride, mode=0, ref_table=np.zeros((1, 9)), tolerances=np.zeros(3),
             carry=np.zeros(8, np.int64), log_x=np.zeros((n_log, N_STATE)),
             log_u=np.zeros((n_log, N_CONTROL)), log_ref=np.zeros((n_log, 9)),
             log_phase=np.zeros(n_log, np.int64), log_tension=np.zeros(n_log),
             log_extremes=np.zeros((n_log, 9)), events=np.zeros((16, 3)))
    a.update(changes)
    return a


def test_valid_arguments_run() -> None:
    a = args()
    kernel.rk4_run(**a)
    assert a["carry"][3] == 3  # samples at steps 0, 5, 10


@pytest.mark.parametrize(("changes", "words"), [
    ({"n_steps": -1}, "n_steps = -1"),
    ({"n_steps": 2**53}, "n_steps"),
    ({"log_every": 0}, "log_every = 0"),
    ({"step_start": -3}, "step_start"),
    ({"step_start": 12}, "step_start = 12"),
    ({"step_end": 2**60}, "step_end"),
    ({"step_end": 5.0}, "step_end must be an integer"),
    ({"log_every": True}, "log_every must be an integer"),
    ({"mode": 2}, "mode = 2"),
    ({"dt": float("nan")}, "dt"),
    ({"dt": 0.0}, "dt"),
    ({"x": np.zeros(18)}, "x must have shape (19)"),
    ({"p": np.zeros(N_PARAMS, np.float32)}, "p must be"),
    ({"ref_table": np.zeros((3, 9))}, "ref_table has 3 rows"),
    ({"ref_table": np.zeros((0, 9))}, "ref_table has 0 rows"),
    ({"log_u": np.zeros((2, N_CONTROL))}, "log_u must have shape (3, 10)"),
    ({"log_extremes": np.zeros((3, 8))}, "log_extremes"),
    ({"log_phase": np.zeros(3)}, "log_phase"),
    ({"carry": np.array([0, 0, 0, 4, 0, 0, 0, 0])}, "carry[logged] = 4"),
    ({"carry": np.array([0, 0, 0, 1, 0, 0, 0, 0])}, "overrun"),
    ({"carry": np.array([0, 0, 0, 0, 17, 0, 0, 0])}, "carry[events] = 17"),
    ({"carry": np.array([-1, 0, 0, 0, 0, 0, 0, 0])}, "carry[waypoint] = -1"),
    ({"log_x": np.zeros((3, N_STATE))[:, ::-1]}, "C-contiguous"),
], ids=lambda v: v if isinstance(v, str) else None)
def test_bad_arguments_are_a_value_error(changes: dict, words: str) -> None:
    a = args()
    a.update(changes)
    before = a["log_x"].copy()
    with pytest.raises(ValueError, match="kernel: ") as error:
        kernel.rk4_run(**a)
    assert words in str(error.value)
    assert np.array_equal(a["log_x"], before)  # nothing ran


def test_log_arrays_too_short_for_the_run() -> None:
    with pytest.raises(ValueError, match="overrun the 2 rows"):
        kernel.rk4_run(**args(n_log=2))


def test_control_and_plant_shapes() -> None:
    x, p = args()["x"], args()["p"]
    with pytest.raises(ValueError, match="u must have shape"):
        kernel.control(x, np.zeros(9), p, np.zeros(9))
    with pytest.raises(ValueError, match="dx must have shape"):
        kernel.plant_derivative(x, 10.0, 0.0, 0.0, 0.0, p, np.zeros(20))



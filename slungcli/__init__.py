"""slung: plan, simulate and analyse missions of a quadrotor carrying a slung load.

The Python API (documented in `slungcli.api` and the README's "Python API" section)::

    import slungcli as slung
    m = slung.scenario(3)
    run = slung.simulate(m)
    result = slung.analyze(run, criteria={"swing.peak_deg": {"max": 10}})

The names are imported on first use (PEP 562), so that `import slungcli` and `slung --help`
import none of numpy, scipy, matplotlib, rich or yaml. No subpackage is named like an API
function (the stages are `mission`, `planning`, `sim`, `log`, `analysis`, `cli`), so
`slungcli.plan` is always the function.
"""

# (no `from __future__ import annotations`: it would be one more public-looking name here)
import importlib as _importlib
from typing import Any as _Any

__version__ = "0.1.0"

# public name -> the module that defines it
_LAZY = {
    "load_mission": "slungcli.api.missions",
    "scenario": "slungcli.api.missions",
    "plan": "slungcli.api.missions",
    "check": "slungcli.api.missions",
    "Trajectory": "slungcli.api.missions",
    "Stability": "slungcli.api.missions",
    "simulate": "slungcli.api.runs",
    "read_log": "slungcli.api.runs",
    "Run": "slungcli.api.runs",
    "analyze": "slungcli.api.analyses",
    "fastest": "slungcli.api.fastest",
    "Analysis": "slungcli.api.analyses",
    "Mission": "slungcli.mission",
    "MissionError": "slungcli.mission",
    "LogError": "slungcli.log.schemas",
    "CriteriaError": "slungcli.analysis.criteria",
    "Event": "slungcli.log.record",
}
__all__ = sorted(_LAZY)


def __getattr__(name: str) -> _Any:
    """The public name `name`, imported from its module on first use (then cached here)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'slungcli' has no attribute {name!r}")
    value = getattr(_importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The public names, and the submodules imported so far."""
    return sorted(set(__all__) | {name for name in globals() if not name.startswith("_")})

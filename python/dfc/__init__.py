"""dfc from Python: compile Dynamic Field Theory architectures, run them against
the worlds dfc ships or one written in Python, step them in a loop of your own,
and read runs, traces and campaigns into NumPy (and pandas when it is installed).

    import dfc
    plan = dfc.compile("architectures/catching.toml")
    run = plan.run(world="catching", scenario="success", seed=1)
    run.channels["mtc.int"]          # NumPy array, one value per step
    run.events                       # what `dfc events` lists

Everything here calls the Rust library (`dfc::api`); nothing is implemented
twice. Errors are subclasses of `DfcError`:

- `CheckError`: the architecture does not check (`.diagnostics`);
- `SetupError`: a run could not start (unknown world, ports that do not fit);
- `RunError`: a run stopped (`.kind`, `.element`, `.step`, `.t`, `.run`);
- `WorldError` (a `RunError`): a world written in Python failed (`.method`,
  `.port`, `.step`; the Python exception is its `__cause__`);
- `TraceError`: a trace could not be read or written;
- `InternalError`: a bug in dfc.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Mapping, Optional, Tuple, Union

from . import _dfc
from ._dfc import (
    CheckError,
    DfcError,
    Diagnostic,
    InternalError,
    Plan,
    Run,
    RunError,
    SetupError,
    Simulation,
    TraceError,
    WorldError,
    check,
    compile,
    read_trace,
)

__version__ = _dfc.__version__

__all__ = [
    "CheckError",
    "DfcError",
    "Diagnostic",
    "InternalError",
    "Plan",
    "Run",
    "RunError",
    "SetupError",
    "Simulation",
    "TraceError",
    "WorldError",
    "campaign",
    "check",
    "compile",
    "read_trace",
]


def _frame_or_list(rows: List[Dict[str, Any]], as_frame: Optional[bool]) -> Any:
    if as_frame is False:
        return rows
    try:
        import pandas as pd
    except ImportError:
        if as_frame:
            raise
        return rows
    flat = []
    for r in rows:
        r = dict(r)
        hits = r.pop("hit", [])
        r["hit_list"] = hits
        flat.append(r)
    return pd.DataFrame(flat)


def campaign(
    path: Union[str, "os.PathLike[str]", None],
    *,
    sequences: int,
    seed: int = 0,
    inclination: Optional[float] = None,
    max_seconds: float = 600.0,
    jobs: Optional[int] = None,
    world_file: Union[str, "os.PathLike[str]", None] = None,
    scenario: Optional[str] = None,
    set: Optional[Mapping[str, float]] = None,
    as_frame: Optional[bool] = None,
) -> Tuple[Any, Dict[str, Any]]:
    """`dfc campaign PATH --sequences N --seed S ...` on the plane world.

    `path=None` runs the scripted hitter. Returns `(rows, summary)`: one row per
    sequence (index, seed, hits, end, t_end, steps, reinjections, error, and the
    hits as `hit_list`) — a pandas DataFrame when pandas is installed (or
    `as_frame=True`), else a list of dicts with the hits under `hit` — and the
    summary of Table 4.1 as a dict (the results file's last line).
    """
    rows, summary = _dfc.campaign(
        path,
        sequences=sequences,
        seed=seed,
        inclination=inclination,
        max_seconds=max_seconds,
        jobs=jobs,
        world_file=world_file,
        scenario=scenario,
        set=dict(set) if set is not None else None,
    )
    return _frame_or_list(json.loads(rows), as_frame), json.loads(summary)


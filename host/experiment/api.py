"""The shot log from Python (a notebook, a script): sessions, shots and Table 4 rows as plain objects.

    from spinrig.host.experiment import api

    with api.open_log() as log:                   # the log `rig` writes, or api.open_log("file.sqlite3")
        print(log.session_names())
        shots = log.shots("sweep")                # measured shots: ShotRecord objects (spin_hz, distance_m, ...)
        rows = log.table4("sweep")                # per setting: n, means, (max-min)/2, sd, model, residual
        frame = log.dataframe("sweep", "table4")  # the same as a pandas DataFrame (when pandas is installed)

Everything returned is a frozen dataclass or a list of them, detached from the database: the log
can be closed and the objects kept. Nothing here writes to the log.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

from spinrig.host.experiment import report
from spinrig.host.experiment.report import SettingSummary
from spinrig.host.experiment.shotlog import Session, ShotLog, ShotRecord
from spinrig.sim.aero import DEFAULT_AERO
from spinrig.sim.options import SimOptions

__all__ = ["Log", "Session", "SettingSummary", "ShotRecord", "open_log"]

TABLES = ("shots", "table4")


class Log:
    """An open shot log; use it as a context manager (or call close())."""

    def __init__(self, path: str | Path | None = None):
        self._log = ShotLog(path, readonly=True)
        self.path = self._log.path

    def __enter__(self) -> Log:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._log.close()

    def session_names(self) -> list[str]:
        return self._log.session_names()

    def sessions(self) -> list[Session]:
        """Every session: name, source, created_at, spins, trials, order_mode, seed, note."""
        return self._log.sessions()

    def session(self, name: str) -> Session:
        return self._log.session(name)

    def shots(self, name: str, everything: bool = False) -> list[ShotRecord]:
        """The session's measured shots in the order they were made; everything=True adds the
        pending, skipped and redone records too."""
        session = self._log.session(name)
        return self._log.shots(session) if everything else self._log.shots(session, statuses=("ok",))

    def table4(self, name: str, model: str | None = None, profile: str = "rig", aero: str = DEFAULT_AERO, **params):
        """`rig report NAME`'s rows: per setting n, mean spin and distance, (max - min)/2, sample sd,
        the model at the mean measured spin and the residual (SettingSummary, unrounded)."""
        shots = report.measured_shots(self._log, self._log.session(name))
        choice = SimOptions(model=model, aero=aero, profile=profile, params=dict(params))
        return report.with_predictions(report.summarise(shots), choice)

    def dataframe(self, name: str, table: str = "shots", **model):
        """shots(name) or table4(name, **model) as a pandas DataFrame, one row per object."""
        if table not in TABLES:
            raise ValueError(f"table must be one of {', '.join(TABLES)}, got {table!r}")
        try:
            import pandas
        except ImportError:
            raise ImportError("dataframe() needs pandas (pip install pandas); shots() and table4() do not") from None
        rows = self.shots(name) if table == "shots" else self.table4(name, **model)
        return pandas.DataFrame([asdict(row) for row in rows])


def open_log(path: str | Path | None = None) -> Log:
    """The shot log at `path`, or the one `rig` uses (--db / RIG_DB aside: $XDG_DATA_HOME/spinrig/shots.sqlite3
    on Linux, the OS's data folder elsewhere). A missing file raises NoShotLog."""
    return Log(path)

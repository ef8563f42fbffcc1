"""A session's Table 4, Graph 4 and last shot for the live view, read from the shot log beside whoever writes it."""

import logging
import threading

from spinrig.host.experiment.report import CURVE_SPINS, fixed, model_distances, summarise, with_predictions
from spinrig.host.experiment.shotlog import ShotLog

log = logging.getLogger(__name__)
POLL_S = 0.25  # how often the log is checked for another process's commits (one cheap PRAGMA)


def curve_payload(sim_options):
    import numpy as np

    start, stop, step = CURVE_SPINS
    spins = np.arange(start, stop + step / 2, step)
    return [[round(float(s), 3), round(float(d), 4)] for s, d in zip(spins, model_distances(spins, sim_options))]


def row_payload(row):
    return {
        "setting_hz": row.setting_hz,
        "n": row.n,
        "spin_hz": row.spin_hz,
        "spin_unc_hz": row.spin_unc_hz,
        "distance_m": row.distance_m,
        "distance_unc_m": row.distance_unc_m,
        "predicted_m": row.predicted_m,
        "residual_m": row.residual_m,
        # rounded as `rig report` prints Table 4
        "text": {
            "setting": fixed(row.setting_hz, 2, sign=True),
            "spin": fixed(row.spin_hz, 2, sign=True),
            "spin_unc": fixed(row.spin_unc_hz, 2),
            "distance": fixed(row.distance_m, 3),
            "distance_unc": fixed(row.distance_unc_m, 3),
            "predicted": fixed(row.predicted_m, 3),
            "residual": fixed(row.residual_m, 3, sign=True),
        },
    }


def last_record_payload(shot):
    return {
        "record": shot.id,
        "status": shot.status,
        "setting_hz": shot.setting_hz,
        "trial": shot.trial,
        "spin_hz": shot.spin_hz,
        "spin_source": shot.spin_source,
        "distance_m": shot.distance_m,
        "first_bounce_m": shot.first_bounce_m,
        "predicted_m": shot.predicted_m,
        "motor_hz": [shot.motor_a_hz, shot.motor_b_hz],
        "recorded_at": shot.recorded_at,
        "entered_at": shot.entered_at,
    }


def session_payload(shot_log, session, sim_options, curve):
    import spinrig.host.experiment.campaign as campaign

    progress = campaign.progress(shot_log, session)
    records = shot_log.shots(session)
    measured = [s for s in records if s.status == "ok"]
    rows = with_predictions(summarise(measured), sim_options) if measured else []
    return {
        "name": session.name,
        "note": session.note,
        "planned": progress.n_planned,
        "measured": progress.n_done,
        "skipped": len(progress.skipped),
        "pending": len(progress.pending),
        "rows": [row_payload(r) for r in rows],
        "shots": [[s.spin_hz, s.distance_m] for s in measured],
        "curve": curve,
        "last": last_record_payload(records[-1]) if records else None,
    }


class SessionWatcher:
    """A thread that republishes the session whenever the log changes (its own SQLite
    connection: WAL lets it read while `session run` writes; PRAGMA data_version tells it when
    another connection committed). poke() makes it look at once."""

    def __init__(self, hub, db_path, name, sim_options, model_label=""):
        self.hub, self.db_path, self.name, self.sim_options = hub, db_path, name, sim_options
        self.model_label = model_label
        self._poked = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="spinrig-view-session", daemon=True)

    def start(self):
        self._thread.start()
        return self

    def poke(self):
        self._poked.set()

    def stop(self):
        self._stop.set()
        self._poked.set()
        self._thread.join(timeout=5)

    def _run(self):
        try:
            with ShotLog(self.db_path, readonly=True) as shot_log:  # never writes a row
                session = shot_log.session(self.name)
                curve = curve_payload(self.sim_options)
                version = None
                while not self._stop.is_set():
                    now = shot_log.db.execute("PRAGMA data_version").fetchone()[0]
                    if now != version or self._poked.is_set():
                        self._poked.clear()
                        version = now
                        payload = session_payload(shot_log, session, self.sim_options, curve)
                        self.hub.publish("session", {**payload, "model": self.model_label})
                    self._poked.wait(POLL_S)
        except Exception as exc:  # the view must never take the command down with it
            log.warning("live view: the session %s cannot be shown: %s", self.name, exc)
            self.hub.publish("session_error", {"error": str(exc)})

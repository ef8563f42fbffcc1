"""The SQLite shot log: schema, migrations, refusing bad files, durable per-shot transactions."""

import sqlite3

import pytest
from experiment_support import FIXTURES, xdg  # noqa: F401  (fixture)

import spinrig.host.experiment.campaign as campaign
from spinrig.host.experiment.shotlog import APPLICATION_ID, SCHEMA_VERSION, ShotLog, ShotLogError, default_db_path


def _new_session(log, name="s", spins=(-10.0, 10.0), trials=2, order="as-given", seed=None):
    slots = campaign.plan_slots(list(spins), trials, order, seed)
    return log.create_session(name, slots, spins=list(spins), trials=trials, order_mode=order, seed=seed)


def _fire(log, session, slot, a=10.0):
    return log.record_firing(
        session, slot, target_hz=slot.setting_hz, motor_a_hz=a, motor_b_hz=a, valve_ms=0, device_shot=1, predicted_m=3.0
    )


def test_a_new_log_lives_in_the_xdg_data_dir_in_wal_mode_at_the_current_schema(xdg):
    with ShotLog() as log:
        assert log.path == xdg["data"] / "spinrig" / "shots.sqlite3" == default_db_path()
        assert log.schema_version == SCHEMA_VERSION
        assert log.db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        assert log.db.execute("PRAGMA application_id").fetchone()[0] == APPLICATION_ID


def test_v1_file_migrates_keeping_every_shot_and_building_the_plan(tmp_path):
    path = tmp_path / "old.sqlite3"
    raw = sqlite3.connect(path)
    raw.executescript((FIXTURES / "shotlog_v1.sql").read_text())
    raw.close()
    with ShotLog(path) as log:
        assert log.schema_version == SCHEMA_VERSION
        s = log.session("court-march")
        assert s.spins == (-10.0, 7.0) and s.trials == 2 and s.source == "rig"
        assert [(x.setting_hz, x.trial) for x in log.plan(s)] == [(-10, 1), (-10, 2), (7, 1), (7, 2)]
        shots = log.shots(s)
        assert [(x.position, x.status, x.spin_hz, x.spin_source, x.distance_m) for x in shots] == [
            (0, "ok", -10.0, "video", 3.495),
            (1, "ok", -8.57, "video", 3.543),
            (2, "ok", 7.0, "setting", 2.987),
        ]
        assert shots[0].recorded_at == shots[0].entered_at == "2024-03-02T10:20:11.000Z"
        todo = campaign.progress(log, s).open_slots()
        assert [(x.setting_hz, x.trial) for x in todo] == [(7.0, 2)]
    with ShotLog(path) as again:  # a migrated file opens as current without change
        assert len(again.shots(again.session("court-march"))) == 3


def _assert_refused_untouched(path, *fragments):
    before = path.read_bytes()
    with pytest.raises(ShotLogError) as refused:
        ShotLog(path)
    message = str(refused.value)
    assert "\n" not in message and str(path) in message
    for fragment in fragments:
        assert fragment in message
    assert path.read_bytes() == before, "the file was modified"
    return message


def test_a_newer_schema_is_refused_and_left_untouched(tmp_path):
    path = tmp_path / "future.sqlite3"
    with ShotLog(path) as log:
        _new_session(log)
        log.db.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    _assert_refused_untouched(path, f"v{SCHEMA_VERSION + 1}", "newer spinrig", "upgrade")


def test_a_damaged_file_is_refused_never_reset(tmp_path):
    path = tmp_path / "shots.sqlite3"
    with ShotLog(path) as log:
        _new_session(log)
    data = bytearray(path.read_bytes())
    data[:16] = b"garbage-garbage!"  # the SQLite header
    path.write_bytes(bytes(data))
    _assert_refused_untouched(path, "not a readable spinrig shot log", "untouched")
    text = tmp_path / "notes.sqlite3"
    text.write_text("just some text, not a database\n" * 40)
    _assert_refused_untouched(text, "not a readable spinrig shot log")


def test_another_applications_sqlite_file_is_refused(tmp_path):
    path = tmp_path / "other.sqlite3"
    other = sqlite3.connect(path)
    other.execute("CREATE TABLE contacts (name TEXT)")
    other.commit()
    other.close()
    _assert_refused_untouched(path, "another application")


def test_a_fired_shot_is_committed_before_its_measurement(tmp_path):
    path = tmp_path / "log.sqlite3"
    with ShotLog(path) as log:
        s = _new_session(log)
        slot = log.plan(s)[0]
        shot_id = _fire(log, s, slot, a=-9.98)
        # another connection (a second process) already sees the pending firing
        seen = sqlite3.connect(path).execute("SELECT status, motor_a_hz FROM shots WHERE id = ?", (shot_id,)).fetchone()
        assert seen == ("pending", -9.98)
        p = campaign.progress(log, s)
        assert list(p.pending) == [0] and p.open_slots()[0] == slot
        log.record_measurement(shot_id, distance_m=3.4, spin_hz=-9.98, spin_source="motors", entry="3.4")
        with pytest.raises(ShotLogError):  # a shot is measured once
            log.record_measurement(shot_id, distance_m=3.5, spin_hz=-9.98, spin_source="motors")
        p = campaign.progress(log, s)
        assert list(p.done) == [0] and not p.pending
        assert [x.position for x in p.open_slots()] == [1, 2, 3]


def test_the_firing_intent_comes_first_and_the_operator_settles_an_unfinished_one(tmp_path):
    with ShotLog(tmp_path / "log.sqlite3") as log:
        s = _new_session(log)
        first, second = log.plan(s)[:2]
        flew = log.record_intent(s, first, target_hz=-10, motor_a_hz=-10.1, motor_b_hz=-9.9)
        prog = campaign.progress(log, s)
        assert list(prog.firing) == [first.position] and prog.open_slots()[0] == first
        log.confirm_flown(flew)
        assert list(campaign.progress(log, s).pending) == [first.position]
        not_flown = log.record_intent(s, second, target_hz=-10, motor_a_hz=None, motor_b_hz=None)
        log.record_not_fired(not_flown, note="refused")
        prog = campaign.progress(log, s)
        assert second.position not in prog.firing and second in prog.open_slots()
        with pytest.raises(ShotLogError, match="not a firing in progress"):
            log.confirm_flown(not_flown)
        statuses = [(x.id, x.status, x.motor_a_hz) for x in log.shots(s)]
        assert statuses == [(flew, "pending", -10.1), (not_flown, "not_fired", None)]


def test_a_v2_log_migrates_to_the_firing_states_keeping_its_shots(tmp_path):
    path = tmp_path / "v2.sqlite3"
    raw = sqlite3.connect(path)
    raw.executescript((FIXTURES / "shotlog_v1.sql").read_text())
    raw.close()
    from spinrig.host.experiment import shotlog

    raw = sqlite3.connect(path, isolation_level=None)
    raw.execute("BEGIN")
    shotlog.MIGRATIONS[1](raw)  # v1 -> v2 only, as the previous spinrig left it
    raw.execute("PRAGMA user_version = 2")
    raw.execute(f"PRAGMA application_id = {APPLICATION_ID}")
    raw.execute("COMMIT")
    columns = ", ".join(row[1] for row in raw.execute("PRAGMA table_info(shots)"))
    before = raw.execute(f"SELECT {columns} FROM shots ORDER BY id").fetchall()
    raw.close()
    with ShotLog(path) as log:
        assert log.schema_version == SCHEMA_VERSION == 4
        assert log.db.execute(f"SELECT {columns} FROM shots ORDER BY id").fetchall() == before
        s = log.session("court-march")
        shot_id = log.record_intent(s, log.plan(s)[0], target_hz=-10, motor_a_hz=None, motor_b_hz=None)
        assert log.shots(s)[-1].id == shot_id and log.shots(s)[-1].status == "firing"


def test_redo_keeps_the_discarded_firing_and_reopens_the_slot_skip_closes_it(tmp_path):
    with ShotLog(tmp_path / "log.sqlite3") as log:
        s = _new_session(log)
        first, second = log.plan(s)[:2]
        log.close_firing(_fire(log, s, first), "redone", note="ball slipped")
        assert campaign.progress(log, s).open_slots()[0] == first
        log.record_measurement(_fire(log, s, first), distance_m=3.3, spin_hz=-10, spin_source="motors")
        log.record_skip(s, second, note="skipped by operator")
        p = campaign.progress(log, s)
        assert [x.status for x in log.shots(s)] == ["redone", "ok", "skipped"]
        assert [x.position for x in p.open_slots()] == [2, 3]
        assert [x.position for x in p.open_slots(include_skipped=True)] == [1, 2, 3]


def test_a_failing_import_leaves_nothing_half_written(tmp_path):
    with ShotLog(tmp_path / "log.sqlite3") as log:
        slots = campaign.plan_slots([-10.0], 1)
        good = {
            "setting_hz": -10.0,
            "trial": 1,
            "status": "ok",
            "distance_m": 3.3,
            "spin_hz": -10.0,
            "spin_source": "video",
        }
        with pytest.raises(ShotLogError, match="not in the plan"):
            log.create_session(
                "s", slots, spins=[-10.0], trials=1, order_mode="as-given", shots=[good, {**good, "setting_hz": 4.0}]
            )
        with pytest.raises(ShotLogError, match="plan: 2 slots"):
            log.create_session("s", slots + slots, spins=[-10.0], trials=1, order_mode="as-given")
        assert log.session_names() == []


def test_session_names_are_unique_and_unknown_names_list_the_known_ones(tmp_path):
    with ShotLog(tmp_path / "log.sqlite3") as log:
        _new_session(log, "first")
        with pytest.raises(ShotLogError, match="already exists"):
            _new_session(log, "first")
        with pytest.raises(ShotLogError, match="did you mean 'first'"):
            log.session("frist")
        with pytest.raises(ShotLogError, match="`rig session list` shows them all"):
            log.session("second")


def test_random_order_is_blocked_by_trial_and_reproducible_from_its_seed():
    spins = [-12.0, -7.0, 0.0, 7.0, 12.0]
    slots = campaign.plan_slots(spins, 3, "random", seed=11)
    assert slots == campaign.plan_slots(spins, 3, "random", seed=11)
    assert [s.position for s in slots] == list(range(15))
    for trial in (1, 2, 3):
        block = [s.setting_hz for s in slots if s.trial == trial]
        assert sorted(block) == spins and slots.index(next(s for s in slots if s.trial == trial)) == (trial - 1) * 5
    orders = {tuple(s.setting_hz for s in campaign.plan_slots(spins, 1, "random", seed=k)) for k in range(20)}
    assert len(orders) > 5, "the order does not depend on the seed"
    as_given = campaign.plan_slots(spins, 2)
    assert [(s.setting_hz, s.trial) for s in as_given[:3]] == [(-12.0, 1), (-12.0, 2), (-7.0, 1)]


def test_the_done_line_counts_in_words(tmp_path):
    with ShotLog(tmp_path / "log.sqlite3") as log:
        one = _new_session(log, "one", spins=(4.0,), trials=1)
        log.record_measurement(_fire(log, one, log.plan(one)[0]), distance_m=3.2, spin_hz=4, spin_source="motors")
        assert (
            campaign.done_line("one", campaign.progress(log, one))
            == "the only shot of one is done (1 measured, 0 skipped): rig report one"
        )
        many = _new_session(log, "many")
        for slot in log.plan(many):
            log.record_skip(many, slot, note="skipped by operator")
        assert campaign.done_line("many", campaign.progress(log, many)).startswith(
            "all 4 shots of many are done (0 measured, 4 skipped)"
        )

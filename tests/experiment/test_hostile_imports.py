"""`rig session import` of hostile files: one line naming the field, exit 2, nothing stored."""

import json

import pytest
from experiment_support import one_line_error, rig, rig_json, xdg  # noqa: F401  (fixture)

GOOD_SHOT = {"setting_hz": 4.0, "trial": 1, "status": "ok", "distance_m": 3.1, "spin_hz": 4.0, "spin_source": "video"}


def _document(**session):
    meta = {"name": "good", "created_at": "2026-01-01T00:00:00.000Z", "trials": 1, "order_mode": "as-given"}
    meta.update(spins=[4.0], source="rig", note="")
    meta.update(session)
    return {
        "format": "spinrig-session",
        "schema": 2,
        "session": meta,
        "plan": [{"position": 0, "setting_hz": 4.0, "trial": 1}],
        "shots": [GOOD_SHOT],
    }


def _import_refused(tmp_path, text, fragment, suffix=".json", stem="doc"):
    path = tmp_path / f"{stem}{suffix}"
    path.write_text(text) if isinstance(text, str) else path.write_bytes(text)
    line = one_line_error(rig("session", "import", str(path)), 2)
    assert fragment in line, line
    assert "Traceback" not in line
    assert rig_json("session", "list", "--json") == []
    return line


HOSTILE_NAMES = [
    "../../evil",
    "a/b",
    "",
    "new\nline",
    "\x1b[31mred",
    "\x1b]0;title\x07",
    "n" * 100_000,
    "weird name $(id)",
]


@pytest.mark.parametrize("name", HOSTILE_NAMES, ids=range(len(HOSTILE_NAMES)))
def test_a_json_session_name_gets_the_same_name_check_as_the_command_line(xdg, tmp_path, name):
    line = _import_refused(tmp_path, json.dumps(_document(name=name)), "session.name")
    assert "not a session name" in line and "\x1b" not in line and len(line) < 400


@pytest.mark.parametrize("stem", ["weird name $(id)", "a\x1b[2Jb", "-starts-with-dash"])
def test_a_csv_file_stem_that_is_no_session_name_asks_for_name(xdg, tmp_path, stem):
    line = _import_refused(tmp_path, "setting_hz,trial,distance_m\n4,1,3.1\n", "--name NAME", ".csv", stem)
    assert "\x1b" not in line


def test_a_csv_trial_of_a_billion_is_refused_at_once_not_planned(xdg, tmp_path):
    _import_refused(tmp_path, "setting_hz,trial,distance_m\n4,1000000000,3.1\n", "trial", ".csv")


@pytest.mark.parametrize(
    "session, fragment",
    [
        ({"spins": "abc"}, "session.spins"),
        ({"spins": [99.0]}, "out of range"),
        ({"spins": [16.5]}, "out of range"),
        ({"spins": [4.0, 4.0]}, "listed twice"),
        ({"trials": 1000000000}, "session.trials"),
        ({"trials": "1"}, "plan"),
        ({"seed": 10**30}, "session.seed"),
        ({"order_mode": "sideways"}, "session.order_mode"),
        ({"note": "x" * 100_000}, "session.note"),
        ({"created_at": "yesterday"}, "session.created_at"),
        ({"created_at": {"a": 1}}, "session.created_at"),
    ],
)
def test_session_fields_out_of_bounds_are_refused_naming_the_field(xdg, tmp_path, session, fragment):
    doc = _document(**session)
    if session.get("trials") == "1":  # a quoted count still counts; the plan then must match it
        doc["plan"] = []
    _import_refused(tmp_path, json.dumps(doc), fragment)


def test_an_infinite_plan_setting_is_refused(xdg, tmp_path):
    doc = _document()
    doc["plan"][0]["setting_hz"] = float("inf")
    _import_refused(tmp_path, json.dumps(doc), "plan[0].setting_hz")


def _without(key, where="session"):
    doc = _document()
    if where == "session":
        del doc["session"][key]
    else:
        del doc[key]
    return json.dumps(doc)


def _with_shot(**shot):
    doc = _document()
    doc["shots"] = [{**GOOD_SHOT, **shot}]
    return json.dumps(doc)


MALFORMED = [
    (_without("name"), "session.name"),
    (_without("trials"), "session.trials"),
    (_without("spins"), "session.spins"),
    (_without("plan", "doc"), "plan: missing"),
    (_without("shots", "doc"), "shots: missing"),
    (_without("session", "doc"), "session: missing"),
    ("[" * 100_000 + "]" * 100_000, "invalid JSON"),
    ('{"format": "spinrig-session", "schema": 2, "session": {"trials": ' + "9" * 5000 + "}}", "invalid JSON"),
    (json.dumps({**_document(), "plan": {"position": 0}}), "plan"),
    (json.dumps({**_document(), "plan": [[0, 4.0, 1]]}), "plan[0]"),
    (json.dumps({**_document(), "shots": [[4.0, 1]]}), "shot 1"),
    (_with_shot(distance_m={"m": 3}), "distance_m"),
    (_with_shot(trial=[1]), "trial"),
    (_with_shot(note=["a"]), "note"),
    (_with_shot(setting_hz=True), "setting_hz"),
    (json.dumps({**_document(), "schema": 0}), "schema"),
    (b"\xff\xfe{}", "UTF-8"),
]


@pytest.mark.parametrize("text, fragment", MALFORMED, ids=range(len(MALFORMED)))
def test_malformed_documents_are_one_line_errors(xdg, tmp_path, text, fragment):
    _import_refused(tmp_path, text, fragment)


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("setting_hz,trial,distance_m\n4,1,3.1,9\n", "more cells"),
        ("setting_hz,trial,distance_m\n4,1\n", "fewer cells"),
        ("setting_hz,trial,distance_m\n4,1," + "9" * 200_000 + "\n", "not CSV"),
        ("setting_hz,trial,distance_m\n4,1," + "9" * 5000 + "\n", "distance_m"),
        ("setting_hz,trial,distance_m\n4,1.5,3.1\n", "trial"),
    ],
)
def test_malformed_csv_is_refused_naming_the_line(xdg, tmp_path, text, fragment):
    line = _import_refused(tmp_path, text, fragment, ".csv", "shots")
    assert "line " in line


def test_a_valid_document_still_round_trips(xdg, tmp_path):
    path = tmp_path / "good.json"
    path.write_text(json.dumps(_document()))
    assert rig_json("--json", "session", "import", str(path)) == {"name": "good", "planned": 1, "measured": 1}
    assert rig("session", "show", "good").exit_code == 0

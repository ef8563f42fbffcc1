"""The operator console of `rig spin` on a real terminal: questions, their answer keys, the legend."""

import os

import pytest
from host_support import scripted_rig

import spinrig.host.device.console as console_module
from spinrig import protocol as P
from spinrig.host.device.connection import RigConnection
from spinrig.host.device.console import OperatorConsole, live_line
from spinrig.host.device.keys import KeyReader

READY = {
    "state": P.STATES.value("READY"),
    "spin_mhz": 8000,
    "meas_a_mhz": 8000,
    "meas_b_mhz": 8000,
    "duty_a_pm": 360,
    "duty_b_pm": 370,
}


def fire_replies(peer):
    """ARM and FIRE as the firmware answers them with no valve fitted, then the SHOT event."""

    def fire(message):
        return [
            P.ack("FIRE", message.seq, shot=1, valve_ms=0),
            peer.event("SHOT", shot=1, spin_mhz=8000, meas_a_mhz=8001, meas_b_mhz=7999, valve_ms=0),
        ]

    return {"ARM": lambda message: P.ack("ARM", message.seq, window_ms=3000), "FIRE": fire}


class Typist:
    """The console's Screen, watched by an operator who answers each question the instant it
    shows (by typing on the terminal); what was shown is kept in `lines`."""

    def __init__(self, terminal, answers):
        self.terminal, self.answers, self.lines = terminal, answers, []

    def ask(self, text):
        self.lines.append(text)
        for start, keys in self.answers.items():
            if text.startswith(start):
                os.write(self.terminal, keys)

    def say(self, text):
        self.lines.append(text)

    def live(self, text):
        self.lines.append(text)


@pytest.fixture
def ready_rig():
    peer = scripted_rig(status=READY)
    peer.handlers.update(fire_replies(peer))
    with RigConnection(peer.path) as rig:
        yield rig, peer
    peer.close()


def test_an_answer_typed_the_instant_the_question_shows_counts(ready_rig, terminal, monkeypatch):
    rig, peer = ready_rig
    master, stream = terminal
    monkeypatch.setattr(console_module, "CONFIRM_TIMEOUT_S", 3.0)
    monkeypatch.setattr(console_module, "MANUAL_VALVE_TIMEOUT_S", 3.0)
    screen = Typist(master, {"fire at": b"y", ">>> no valve fitted": b"\r"})
    with KeyReader(stream) as keys:
        console = OperatorConsole(rig, keys, 8.0, screen, respin=lambda: None)
        console.fire()
    assert [s.shot for s in console.shots] == [1], screen.lines
    assert [m.name for m in peer.received()].count("FIRE") == 1
    assert any(line.startswith("shot #1 ") and "opened by hand" in line for line in screen.lines)


def test_a_key_typed_before_the_question_does_not_answer_it(ready_rig, terminal, monkeypatch):
    rig, peer = ready_rig
    master, stream = terminal
    monkeypatch.setattr(console_module, "CONFIRM_TIMEOUT_S", 0.5)
    screen = Typist(master, {})
    with KeyReader(stream) as keys:
        console = OperatorConsole(rig, keys, 8.0, screen, respin=lambda: None)
        os.write(master, b"y")  # an old key, typed ahead of the question
        console.fire()
    assert console.shots == [] and "not fired" in screen.lines
    assert peer.received("ARM") == []


def test_the_live_line_carries_the_callers_key_legend(ready_rig, terminal):
    rig, _ = ready_rig
    _, stream = terminal
    screen = Typist(None, {})
    with KeyReader(stream) as keys:
        OperatorConsole(rig, keys, 8.0, screen, respin=lambda: None, legend="[f]ire [s]kip [q]uit").refresh()
    assert screen.lines[-1].startswith("READY ") and screen.lines[-1].endswith("   [f]ire [s]kip [q]uit")
    status = rig.status()
    assert live_line(status).endswith("   [f]ire [s]top [r]espin [q]uit")


@pytest.mark.parametrize("answer", [b"q", b"s", None], ids=["q", "s", "no answer"])
def test_a_manual_valve_not_opened_records_no_shot(ready_rig, terminal, monkeypatch, answer):
    rig, peer = ready_rig
    master, stream = terminal
    monkeypatch.setattr(console_module, "CONFIRM_TIMEOUT_S", 3.0)
    monkeypatch.setattr(console_module, "MANUAL_VALVE_TIMEOUT_S", 0.5)
    answers = {"fire at": b"y"} | ({">>> no valve fitted": answer} if answer else {})
    screen = Typist(master, answers)
    with KeyReader(stream) as keys:
        console = OperatorConsole(rig, keys, 8.0, screen, respin=lambda: None)
        console.fire()
    assert [m.name for m in peer.received()].count("FIRE") == 1
    assert console.shots == [], "only Enter says the valve was opened"
    assert "valve not opened: no shot recorded" in screen.lines
    assert not any(line.startswith("shot #") for line in screen.lines)

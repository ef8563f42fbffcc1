"""`rig check` on an emulated rig with wiring faults, answered by an operator who watches the rig."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
from dataclasses import dataclass, field

import serial

from spinrig import protocol as P
from spinrig.host.device.client import Client
from spinrig.host.emulator.harness import Emulator

VALVE_PIN = 8  # the emulated valve's driver (firmware/emulator/README.md)
TURNING_HZ = 0.05  # a shaft the operator sees turn
QUESTIONS = {  # question text -> what the operator looks at
    re.compile(r"did motor ([AB])'s half-sphere"): "turned",
    re.compile(r"half-sphere ([AB]) \(motor [AB]\) turns gently for topspin"): "topspin",
    re.compile(r"did the valve click"): "click",
    re.compile(r"fire the valve|to the rig's EEPROM\?"): "permit",
    re.compile(r"turn half-sphere ([AB]) by hand through (\d+) full turns"): "hand",
}
HAND_HZ = 5.0  # the operator's pace turning a half-sphere by hand (brisk: the encoder counts any pace)


def configured_eeprom(path, ppr=20, **config):
    """An EEPROM image configured as a builder would (enc_ppr, the valve on D8), made on a healthy rig."""
    config = {"enc_ppr": ppr, "valve_pin": VALVE_PIN, **config}
    with Emulator(eeprom=path, ppr=ppr, speed=1.0) as emu:
        with serial.Serial(emu.port, P.BAUD, timeout=0.05) as port, Client(port) as client:
            client.connect()
            for key, value in config.items():
                client.config_set(key, value)
            client.config_save()
    return path


def start_rig(eeprom, image, wiring=(), ppr=20):
    """An emulated rig with these wiring faults, booted from a copy of the EEPROM `image`."""
    shutil.copyfile(image, eeprom)
    emu = Emulator(eeprom=eeprom, ppr=ppr, speed=1.0, wiring=wiring).start()
    emu.reset(flush=True)
    return emu


class Operator:
    """Answers each question from what the emulated hardware does at that moment (its status);
    permissions as `permit(question)` says; None (Ctrl-C instead of an answer) at `interrupt`;
    asked to turn a half-sphere by hand, turns it `hand_turns(asked)` times (the count asked for
    unless told) and says y, or says n when that is None."""

    def __init__(self, emu, permit=lambda question: True, interrupt=None, hand_turns=lambda asked: asked):
        self.emu = emu
        self.permit = permit
        self.interrupt = interrupt
        self.hand_turns = hand_turns
        self.clicks = emu.status()["valve"]["clicks"]
        self.asked = []

    def answer(self, question):
        for pattern, kind in QUESTIONS.items():
            found = pattern.search(question)
            if found:
                break
        else:
            raise AssertionError(f"a question the operator does not understand: {question}")
        if kind == self.interrupt:
            return None
        if kind == "permit":
            return "y" if self.permit(question) else "n"
        if kind == "hand":
            turns = self.hand_turns(int(found.group(2)))
            if turns is None:
                return "n"
            self.emu.hand(found.group(1).lower(), turns, turns / HAND_HZ)
            self.emu.wait_sim(turns / HAND_HZ + 0.05)
            self.asked.append((question, True))
            return "y"
        status = self.emu.status()
        if kind == "turned":
            seen = abs(status["motors"][found.group(1).lower()]["hz"]) > TURNING_HZ
        elif kind == "topspin":
            seen = status["motors"][found.group(1).lower()]["spin_hz"] > TURNING_HZ
        else:
            seen = status["valve"]["clicks"] > self.clicks
        self.asked.append((question, seen))
        return "y" if seen else "n"


@dataclass
class CheckRun:
    code: int
    stdout: str
    stderr: str
    asked: list = field(default_factory=list)

    @property
    def report(self):
        return json.loads(self.stdout.strip().splitlines()[-1])

    def result(self, name):
        return next(c for c in self.report["checks"] if c["name"] == name)

    def results(self):
        return {c["name"]: c["result"] for c in self.report["checks"]}

    def fixes(self):
        return [fix for c in self.report["checks"] for fix in c["fixes"]]


def rig_env(cache_dir):
    env = {k: v for k, v in os.environ.items() if not k.startswith("RIG_")}
    env["XDG_CACHE_HOME"] = str(cache_dir)
    return env


def rig(emu, *args, env, stdin=None, timeout=120):
    """`rig --port PTY ARGS` as a child process (the real CLI on the emulated rig's pty)."""
    command = [sys.executable, "-m", "spinrig.host.cli", "--port", emu.port, *map(str, args)]
    return subprocess.run(command, input=stdin, capture_output=True, text=True, env=env, timeout=timeout)


def run_check(emu, *args, env, operator=None, timeout=120):
    """`rig check ARGS` with its questions answered by `operator` (None: stdin closed at once)."""
    command = [sys.executable, "-m", "spinrig.host.cli", "--port", emu.port, "check", *map(str, args)]
    child = subprocess.Popen(
        command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, bufsize=1
    )
    if operator is None:
        child.stdin.close()
    stderr_lines = []

    def answer_questions():
        for line in child.stderr:
            stderr_lines.append(line)
            if line.startswith("? ") and operator is not None:
                answer = operator.answer(line)
                if answer is None:
                    child.send_signal(signal.SIGINT)
                    continue
                try:
                    child.stdin.write(answer + "\n")
                    child.stdin.flush()
                except (BrokenPipeError, ValueError):
                    return

    reader = threading.Thread(target=answer_questions, daemon=True)
    reader.start()
    try:
        stdout = child.stdout.read()
        child.wait(timeout=timeout)
    finally:
        if child.poll() is None:
            child.kill()
        reader.join(timeout=5)
    return CheckRun(child.returncode, stdout, "".join(stderr_lines), operator.asked if operator else [])

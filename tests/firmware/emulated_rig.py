"""The emulated rig as the firmware tests drive it: the real image in the simavr harness
(`emu://`), the host client on its pty, and waits measured in simulated time."""

from __future__ import annotations

import contextlib
import queue
from pathlib import Path

import serial

import spinrig.host.emulator.harness as emulator_module
from spinrig import protocol as P
from spinrig.host.device.client import Client

MOTORS = ("a", "b")


class EmulatedRig:
    """One emulator (real-time paced) with a connected client and an event queue."""

    def __init__(self, eeprom: Path, ppr: int = 20, **plant):
        emulator_module.register()
        options = "".join(f"&{key}={value}" for key, value in plant.items())
        self.port = serial.serial_for_url(
            f"emu://?ppr={ppr}&speed=1&eeprom={eeprom}{options}", baudrate=P.BAUD, timeout=0.05
        )
        self.emu = self.port.emulator
        self.client: Client | None = None
        self.connect()

    def connect(self):
        self.client = Client(self.port)
        self.events = self.client.event_queue()
        self.hello = self.client.connect()
        self.client.start_keepalive()

    def close(self):
        self.client.close()
        self.port.close()

    @contextlib.contextmanager
    def raw_port(self):
        """The bare port, the client's threads stopped (for byte-level exchanges); reconnects after."""
        self.client.close()
        try:
            yield self.port
        finally:
            self.client = Client(self.port)
            self.events = self.client.event_queue()
            self.client.start_keepalive()

    # ---- time and events

    def now(self) -> float:
        return self.emu.ping()

    def drain(self) -> list[P.Message]:
        out = []
        with contextlib.suppress(queue.Empty):
            while True:
                out.append(self.events.get_nowait())
        return out

    def wait_event(self, name: str, sim_s: float, where=lambda m: True) -> P.Message | None:
        """The next event `name` matching `where` within sim_s simulated seconds, else None."""
        end = self.now() + sim_s
        while True:
            for message in self.drain():
                if message.name == name and where(message):
                    return message
            if self.now() >= end:
                return None
            self.emu.wait_sim(0.02)

    def wait_state(self, state: str, sim_s: float) -> P.Message | None:
        """The next STATE event entering `state` within sim_s simulated seconds, else None."""
        code = P.STATES.value(state)
        return self.wait_event("STATE", sim_s, lambda m: m["state"] == code)

    def motor(self, m: str) -> dict:
        return self.emu.status()["motors"][m]

    # ---- a known starting point between tests

    def recover(self):
        """Back to IDLE on the defaults: injections cleared, latches cleared, motors stopped."""
        self.emu.clear("all")
        self.client.clear()
        self.client.stop()
        self.emu.wait_sim(0.3)  # STOP ramps the duty down through the slew limit
        self.client.config_reset()
        self.drain()

    def spin_ready(self, hz: float, sim_s: float = 3.0) -> P.Message | None:
        self.drain()
        self.client.spin(hz)
        return self.wait_state("READY", sim_s)

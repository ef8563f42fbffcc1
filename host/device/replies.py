"""Device replies and events in host units: Hz floats and seconds instead of mHz and ms on the wire."""

from __future__ import annotations

from dataclasses import dataclass, field

from spinrig.host.base.units import mhz_to_hz
from spinrig.protocol import CAPS, CONFIG_STATUS, FAULTS, FLAGS, REQUESTS, RESET_CAUSES, state_name


def _spin_limit_hz() -> float:
    spin = next(f for f in REQUESTS["SPIN"].args if f.name == "spin_mhz")
    return mhz_to_hz(spin.max)


SPIN_LIMIT_HZ = _spin_limit_hz()  # the rig's spin range, -16..16 Hz in the spec: SPIN's spin_mhz


@dataclass(frozen=True)
class Hello:
    """The HELLO reply or BOOT event: who the device is."""

    protocol: tuple[int, int]
    schema_hash: int
    firmware: tuple[int, int, int]
    caps: list[str]
    motors: int
    boot_count: int
    reset_cause: list[str]
    config_status: str
    fields: dict = field(repr=False, default_factory=dict)

    @classmethod
    def from_fields(cls, f: dict) -> "Hello":
        return cls(
            (f["proto_major"], f["proto_minor"]),
            f["schema_hash"],
            (f["fw_major"], f["fw_minor"], f["fw_patch"]),
            CAPS.names(f["caps"]),
            f["motors"],
            f["boot_count"],
            RESET_CAUSES.names(f["reset_cause"]),
            CONFIG_STATUS.name(f["config_status"]),
            dict(f),
        )

    @property
    def protocol_text(self) -> str:
        return f"{self.protocol[0]}.{self.protocol[1]}"

    @property
    def firmware_text(self) -> str:
        return ".".join(map(str, self.firmware))

    @property
    def encoders(self) -> bool:
        return "ENCODERS" in self.caps

    @property
    def valve(self) -> bool:
        return "VALVE" in self.caps


@dataclass(frozen=True)
class Status:
    """The STATUS reply or a TEL event: state, flags, faults, target and measured spin, duties."""

    state: str
    flags: list[str]
    faults: list[str]
    target_hz: float
    measured_hz: tuple[float, float]
    duty_pm: tuple[int, int]
    fields: dict = field(repr=False, default_factory=dict)

    @classmethod
    def from_fields(cls, f: dict) -> "Status":
        return cls(
            state_name(f["state"]),
            FLAGS.names(f["flags"]),
            FAULTS.names(f["faults"]),
            mhz_to_hz(f["spin_mhz"]),
            (mhz_to_hz(f["meas_a_mhz"]), mhz_to_hz(f["meas_b_mhz"])),
            (f["duty_a_pm"], f["duty_b_pm"]),
            dict(f),
        )

    @property
    def open_loop(self) -> bool:
        return "OPEN_LOOP" in self.flags


@dataclass(frozen=True)
class Spin:
    target_hz: float
    state: str


@dataclass(frozen=True)
class Cleared:
    was: str  # the state that was cleared (IDLE when nothing was latched)
    faults: list[str]  # the fault bits that were cleared


@dataclass(frozen=True)
class FireReply:
    """The FIRE reply: the device's shot number and how long the valve opens."""

    shot: int
    valve_s: float  # 0: no valve fitted, the operator opens it now

    @property
    def manual(self) -> bool:
        return self.valve_s == 0

"""Device replies and events in host units: Hz floats and seconds instead of mHz and ms on the wire."""

from __future__ import annotations

from dataclasses import dataclass, field

from spinrig.protocol import CAPS, CONFIG_STATUS, FAULTS, FLAGS, RESET_CAUSES, state_name

MHZ_PER_HZ = 1000
MS_PER_S = 1000


def hz_to_mhz(hz: float) -> int:
    """Spin on the wire: integer mHz, rounded to the nearest (10.0004 Hz -> 10000 mHz)."""
    return int(round(hz * MHZ_PER_HZ))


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
            f["spin_mhz"] / MHZ_PER_HZ,
            (f["meas_a_mhz"] / MHZ_PER_HZ, f["meas_b_mhz"] / MHZ_PER_HZ),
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
class Shot:
    shot: int
    valve_s: float  # 0: no valve fitted, the operator opens it now

    @property
    def manual(self) -> bool:
        return self.valve_s == 0

"""`rig check`'s bring-up checks: link, encoders at rest, valve, each motor alone, direction, ppr.

Each check takes the Bringup (a connected RigConnection, an `ask` callback, the check duty) and
returns a CheckResult: PASS, FAIL (with the one-line fixes: the wire, the jumper, the config key
and the command) or SKIPPED (with the reason). Nothing here prints or reads a terminal: the
operator is `ask(Question) -> True | False | None` (None: no answer), given by the command line.

They run in CHECKS order, not the order a builder meets the faults in: the encoders are listened
to at rest and the valve is pulsed while the motors are still off from boot, and the motors are
pulsed before anything spins both of them; the half-spheres are turned by hand last, so answers
piped for the questions before it still meet their questions. A check whose prerequisite failed
is SKIPPED (a noisy encoder line makes every speed reading doubtful; a motor that races at low
duty must not spin).

Timing is counted in telemetry samples (the rig's own clock, TEL every CHECK_TEL_S), so the
checks mean the same on a board and on an emulated rig that runs slower than real time.
"""

from dataclasses import dataclass, field

from spinrig.host.base.errors import DeviceFault
from spinrig.host.device.replies import Status
from spinrig.host.device.spinning import fire_shot, spin_up

CHECKS = ("link", "encoders", "valve", "motors", "direction", "ppr")
REQUIRES = {  # a FAIL here SKIPs the check
    "link": (),
    "encoders": ("link",),
    "valve": ("link", "encoders"),
    "motors": ("link", "encoders"),
    "direction": ("link", "encoders", "motors"),
    "ppr": ("link", "encoders", "motors"),  # motors: each encoder is known to count
}
PASS, FAIL, SKIPPED = "PASS", "FAIL", "SKIPPED"
STEPS = {  # what the operator sees happen, said as each check starts
    "link": "versions, config, counters",
    "encoders": "motors off, listening to the encoders",
    "valve": "motors off, one valve pulse",
    "motors": "each motor alone, a short gentle pulse",
    "direction": "a gentle topspin",
    "ppr": "motors off, each half-sphere turned by hand",
}

CHECK_DUTY_PM = 200  # the gentle pulse: about 3.7 Hz on a free shaft with the default feed-forward
CHECK_DUTY_MIN_PM = 100  # below this a shaft may not overcome its static friction
CHECK_DUTY_MAX_PM = 300  # never more during the checks: under half the speed of the spin range's end
CHECK_TEL_S = 0.02  # telemetry period during the checks (restored afterwards)
PULSE_S = 0.3  # each motor's pulse, shorter than the firmware's stall_ms ...
PULSE_STALL_FRACTION = 0.6  # ... by this margin at least (a silent encoder must not latch STALL)
AFTER_PULSE_S = 0.2  # the speed estimate lags the shaft: keep listening this long after the pulse
REST_WAIT_S = 4.0  # a coasting half-sphere takes about 3 s from the check speed to a standstill
REST_QUIET_S = 0.1  # "at rest": every speed reads 0 this long
REST_LISTEN_S = 0.5  # encoders at rest: listen this long for spurious pulses
MOVED_HZ = 0.5  # a channel that read this much saw its shaft turn
JUMPER_RATIO = 2.0  # faster than this times the feed-forward speed of the duty: the enable pin is ignored
# (the short pulse reaches about 70 % of its speed: a disc with twice enc_ppr slots stays below this)
DIRECTION_HZ = 3.0  # the gentle topspin for the direction questions
SPINUP_TIMEOUT_S = 8.0
TEL_SILENCE_S = 2.0  # no telemetry for this long (wall clock): the rig stopped talking
HAND_TURNS = 3  # the operator turns each half-sphere this many times by hand ...
HAND_TOLERANCE = 0.2  # ... and the encoder must read that within this fraction (a hand's count, the edges)
HAND_MIN_TURNS = 0.25  # less than this read: the half-sphere was not turned (its encoder counted in `motors`)
HAND_TAIL_S = 0.35  # the speed estimate decays for RIG_ENC_TIMEOUT_US (0.3 s) after the last edge
HAND_MAX_SAMPLES = 9000  # the event queue holds 10000: an answer later than this loses the first samples

PINS = {  # per motor: enable (PWM) pin, its jumper, direction pins, outputs, encoder pin
    "a": {"en": "D9", "jumper": "ENA", "in": "D7/D6 → IN1/IN2", "out": "OUT1/OUT2", "enc": "D2 (INT0)"},
    "b": {"en": "D10", "jumper": "ENB", "in": "D5/D4 → IN3/IN4", "out": "OUT3/OUT4", "enc": "D3 (INT1)"},
}
MOTORS = ("a", "b")


@dataclass(frozen=True)
class Question:
    """What `ask` is asked: an observation of the operator's, or a permission (`confirm`)."""

    key: str  # e.g. "turned_a", "topspin_b", "valve_click", "fire_valve", "save_config"
    text: str
    confirm: bool = False  # a permission: --yes grants it
    healthy: bool | None = True  # the answer a healthy rig gives; None: the operator must act, none is assumed


@dataclass
class CheckResult:
    name: str
    result: str  # PASS, FAIL or SKIPPED
    detail: str
    fixes: list = field(default_factory=list)
    data: dict = field(default_factory=dict)

    def as_dict(self):
        return {"name": self.name, "result": self.result, "detail": self.detail, "fixes": self.fixes, **self.data}


@dataclass
class Pulse:
    """What one motor's pulse showed: how far each encoder channel's speed rose, faults, the operator's word."""

    own_hz: float  # the driven motor's channel
    other_hz: float  # the other motor's channel
    faults: list
    turned: bool | None = None  # asked only when no channel moved


class Telemetry:
    """TEL samples from the rig's event feed, counted in its own time; FAULT events kept."""

    def __init__(self, rig):
        self.rig = rig
        self.faults = []  # fault names reported since the last take_faults()

    def samples(self, seconds):
        import time

        wanted = max(1, int(round(seconds / CHECK_TEL_S)))
        out = []
        silent_since = time.monotonic()
        while len(out) < wanted:
            self.rig.check_link()
            message = self.rig.events.get(0.1)
            if message is None:
                if time.monotonic() - silent_since > TEL_SILENCE_S:
                    raise DeviceFault("no telemetry from the rig during the checks: see `rig status`")
                continue
            silent_since = time.monotonic()
            if message.name == "TEL":
                out.append(Status.from_fields(message.fields))
            elif message.name == "FAULT":
                from spinrig.protocol import FAULTS

                self.faults += FAULTS.names(message["fault"])
        return out

    def wait_for_rest(self, max_s=REST_WAIT_S):
        """Until every speed reads 0 for REST_QUIET_S; False if that does not happen within max_s."""
        needed = max(1, int(round(REST_QUIET_S / CHECK_TEL_S)))
        quiet = 0
        for _ in range(int(round(max_s / CHECK_TEL_S))):
            reading = self.samples(CHECK_TEL_S)[0]
            quiet = quiet + 1 if not any(reading.measured_hz) else 0
            if quiet >= needed:
                return True
        return False

    def turns_while(self, act, index):
        """act()'s result and the turns channel `index` read meanwhile: the TEL speeds queued while
        the operator acted, and the estimate's decay after it, each counted for one TEL period."""
        self.rig.events.drain()
        result = act()
        queued = []
        while (message := self.rig.events.get(0)) is not None:
            if message.name == "TEL":
                queued.append(Status.from_fields(message.fields))
        samples = queued + self.samples(HAND_TAIL_S)
        return result, sum(abs(s.measured_hz[index]) for s in samples) * CHECK_TEL_S, len(queued)

    def take_faults(self):
        faults, self.faults = self.faults, []
        return faults


def peak(samples, index):
    return max((abs(s.measured_hz[index]) for s in samples), default=0.0)


def rise(before, samples, index):
    """How far a channel's speed rose above where it was: a coasting shaft only slows down."""
    return max(0.0, peak(samples, index) - abs(before.measured_hz[index]))


class Bringup:
    """One run of the checks on a connected rig (spinrig.host.device.connection.RigConnection)."""

    def __init__(self, rig, ask, duty_pm=CHECK_DUTY_PM, say=lambda text: None):
        if not CHECK_DUTY_MIN_PM <= duty_pm <= CHECK_DUTY_MAX_PM:
            raise ValueError(f"check duty must be {CHECK_DUTY_MIN_PM}..{CHECK_DUTY_MAX_PM} permille, got {duty_pm}")
        self.rig, self.ask, self.duty_pm, self.say = rig, ask, duty_pm, say
        self.tel = Telemetry(rig)
        self.hello = rig.hello
        self.results = {}
        self.changes = {}  # config key -> (old, new) proposed by the checks
        self.saved = False
        self.tel_ms = None  # the rig's telemetry period before the checks

    # ---------------------------------------------------------------- running

    def run(self, only=CHECKS):
        """Run the chosen checks in CHECKS order; the results in that order."""
        self.tel_ms = self.rig.config_get("tel_ms")
        self.rig.tel_rate(CHECK_TEL_S)
        try:
            for name in CHECKS:
                if name not in only:
                    continue
                failed = [r for r in REQUIRES[name] if self.results.get(r) and self.results[r].result == FAIL]
                if failed:
                    self.results[name] = CheckResult(name, SKIPPED, f"fix the {failed[0]} check first")
                    continue
                self.say(f"checking {name}: {STEPS[name]}")
                self.results[name] = getattr(self, f"check_{name}")()
        finally:  # the motors: the connection STOPs them on every way out, and says so
            if self.rig.link_alive():
                self.rig.tel_rate(self.tel_ms / 1000.0)
        return [self.results[name] for name in CHECKS if name in self.results]

    def _stop_and_settle(self):
        """Motors off (STOP, through the slew limit) and any fault the check provoked cleared."""
        self.rig.stop()
        for _ in range(int(round(1.0 / CHECK_TEL_S))):
            reading = self.tel.samples(CHECK_TEL_S)[0]
            if reading.state in ("FAULT", "ESTOP") or reading.duty_pm == (0, 0):
                break
        if reading.state == "FAULT":
            self.rig.clear()
        return reading

    # ---------------------------------------------------------------- link

    def check_link(self):
        from spinrig import protocol as P

        hello, rig = self.hello, self.rig
        counters = rig.counters()
        status = rig.status()
        host = f"{P.PROTOCOL_VERSION[0]}.{P.PROTOCOL_VERSION[1]}"
        cause = ", ".join(hello.reset_cause) or "unknown (the bootloader hides it)"
        entry = P.CONFIG_STATUS.by_name.get(hello.config_status)
        source = entry.doc[0].lower() + entry.doc[1:].rstrip(".") if entry else hello.config_status
        detail = (
            f"firmware {hello.firmware_text}, protocol {hello.protocol_text} (host {host}), "
            f"{source}, boot #{hello.boot_count}, last reset {cause}, "
            f"{counters['crc_errors']} CRC errors, {counters['bad_frames']} bad frames"
        )
        data = {"firmware": hello.firmware_text, "protocol": hello.protocol_text, "config": hello.config_status}
        fixes = []
        if hello.protocol != P.PROTOCOL_VERSION or hello.schema_hash != P.SCHEMA_HASH:
            fixes.append(f"the firmware speaks protocol {hello.protocol_text}, this host {host}: `make flash`")
        if status.state == "ESTOP":
            fixes.append("the emergency stop is latched: make the rig safe, then `rig clear`")
        elif status.state == "FAULT":
            fixes.append(f"a fault is latched ({', '.join(status.faults)}): `rig status`, fix it, then `rig clear`")
        return CheckResult("link", FAIL if fixes else PASS, detail, fixes, data)

    # ---------------------------------------------------------------- encoders at rest

    def check_encoders(self):
        if not self.hello.encoders:
            return CheckResult("encoders", SKIPPED, "no encoders (enc_ppr 0): the rig runs open loop")
        self._stop_and_settle()
        self.tel.wait_for_rest()  # a shaft still coasting from before; a noisy line never reads 0
        samples = self.tel.samples(REST_LISTEN_S)
        noisy = [m for i, m in enumerate(MOTORS) if peak(samples, i) > 0]
        data = {"rest_peak_hz": {m: round(peak(samples, i), 3) for i, m in enumerate(MOTORS)}}
        if not noisy:
            return CheckResult(
                "encoders", PASS, f"both encoders quiet for {REST_LISTEN_S:g} s with the motors off", [], data
            )
        fixes = [
            f"the encoder line on {PINS[m]['enc']} (encoder {m.upper()}'s) counts with the motors off (reads up to "
            f"{data['rest_peak_hz'][m]:.1f} Hz): fit a 10 kΩ pull-up from {PINS[m]['enc'].split()[0]} to 5 V "
            "and route its cable away from the motor leads"
            for m in noisy
        ]
        lines = " and ".join(PINS[m]["enc"] for m in noisy)
        return CheckResult("encoders", FAIL, f"pulses at rest on {lines}", fixes, data)

    # ---------------------------------------------------------------- valve

    def check_valve(self):
        rig = self.rig
        if not self.hello.valve:
            return CheckResult(
                "valve", SKIPPED, "valve_pin is 0 (manual valve): `rig config set valve_pin 8 --save` if one is fitted"
            )
        pin = rig.config_get("valve_pin")
        if not self.ask(Question("fire_valve", f"fire the valve on D{pin} once (the motors stay off)?", confirm=True)):
            return CheckResult("valve", SKIPPED, "not confirmed: the valve was not fired", [], {"valve_pin": pin})
        self._stop_and_settle()
        up = spin_up(self.rig, 0.0, SPINUP_TIMEOUT_S)
        if not up.ready:
            self._stop_and_settle()
            return CheckResult("valve", SKIPPED, "the rig did not get READY at 0 Hz to fire", [], {"valve_pin": pin})
        shot = fire_shot(self.rig, 0.0)
        self._stop_and_settle()
        clicked = self.ask(Question("valve_click", f"did the valve click (a {shot.valve_ms} ms pulse on D{pin})?"))
        data = {"valve_pin": pin, "valve_ms": shot.valve_ms}
        if clicked is None:
            return CheckResult("valve", SKIPPED, "no answer whether the valve clicked", [], data)
        if clicked:
            return CheckResult("valve", PASS, f"the valve on D{pin} clicked", [], data)
        fix = (
            f"the valve did not click: check the driver's input on D{pin} (valve_pin {pin}), its supply and the "
            "solenoid's leads; if it is wired to another pin, `rig config set valve_pin N --save`"
        )
        return CheckResult("valve", FAIL, f"a {shot.valve_ms} ms pulse on D{pin}, no click", [fix], data)

    # ---------------------------------------------------------------- each motor alone

    def _pulse_s(self):
        stall_s = self.rig.config_get("stall_ms") / 1000.0
        return min(PULSE_S, PULSE_STALL_FRACTION * stall_s)

    def _pulse(self, index):
        """One motor alone at the check duty, forward in its own frame; the samples until after it."""
        self.rig.motor(index, self.duty_pm)
        samples = self.tel.samples(self._pulse_s())
        self.rig.motor(index, 0)
        return samples + self.tel.samples(AFTER_PULSE_S)

    def _expected_hz(self, motor):
        """The speed the feed-forward map gives the check duty (config ff_offset/ff_slope)."""
        rig = self.rig
        offset = rig.config_get(f"ff_offset_{motor}_fwd")
        slope = rig.config_get(f"ff_slope_{motor}_fwd") / 100.0
        return max(0.0, self.duty_pm - offset) / slope if slope else 0.0

    def check_motors(self):
        if not self.hello.encoders:
            return self._motors_by_eye()
        self._stop_and_settle()
        if not self.tel.wait_for_rest():
            return CheckResult(
                "motors", SKIPPED, "the encoders never read 0 with the motors off: run `rig check --only encoders`"
            )
        pulses = {}
        for index, motor in enumerate(MOTORS):
            self.tel.take_faults()
            before = self.tel.samples(CHECK_TEL_S)[0]  # the motor pulsed before may still coast down
            samples = self._pulse(index)
            rises = [rise(before, samples, i) for i in range(len(MOTORS))]
            pulse = Pulse(rises[index], rises[1 - index], self.tel.take_faults())
            if max(rises) < MOVED_HZ:
                pulse.turned = self.ask(
                    Question(f"turned_{motor}", f"did motor {motor.upper()}'s half-sphere turn just now?")
                )
            self._stop_and_settle()
            pulses[motor] = pulse
        return self._judge_motors(pulses)

    def _judge_motors(self, pulses):
        duty = self.duty_pm / 10.0
        fixes, notes = [], []
        silent, crossed = {}, []
        for index, motor in enumerate(MOTORS):
            pulse = pulses[motor]
            own, cross, turned = pulse.own_hz, pulse.other_hz, pulse.turned
            M, pins = motor.upper(), PINS[motor]
            expected = self._expected_hz(motor)
            fastest = max(own, cross)
            overspeed = any(f.startswith("OVERSPEED") for f in pulse.faults)
            raced = overspeed or fastest > JUMPER_RATIO * max(expected, MOVED_HZ)
            if fastest >= MOVED_HZ and raced:
                fixes.append(
                    f"motor {M} runs at {fastest:.1f} Hz on a {duty:g} % pulse (full speed, not about {expected:.1f} Hz): "
                    f"remove the {pins['jumper']} jumper on the L298N ({pins['en']} drives {pins['jumper']})"
                )
            if own >= MOVED_HZ and cross >= MOVED_HZ:
                fixes.append(
                    f"both encoders count while motor {M} alone turns: take the ball out of the half-spheres, "
                    "and give each encoder its own signal wire"
                )
            elif cross >= MOVED_HZ:
                crossed.append(f"motor {M}'s pulses arrive on {PINS[MOTORS[1 - index]]['enc']}")
            elif own < MOVED_HZ:
                silent[motor] = turned
            notes.append(f"{M} {own:.1f}/{cross:.1f} Hz")
        if crossed:
            fixes.append(
                f"the encoder wires are swapped ({', '.join(crossed)}): encoder A's output goes to D2 (INT0), "
                "encoder B's to D3 (INT1)"
            )
        dead = [m for m, turned in silent.items() if turned]
        still = [m for m, turned in silent.items() if turned is False]
        unknown = [m for m, turned in silent.items() if turned is None]
        for m in dead:
            fixes.append(
                f"encoder {m.upper()} never counts although motor {m.upper()} turns: check its output to "
                f"{PINS[m]['enc']}, its 5 V and GND, and that the disc passes the sensor's slot"
            )
        if len(still) == len(MOTORS):
            fixes.append(
                "neither motor turns: switch on the motor supply (the L298N's +12 V and GND, "
                "its ground shared with the Uno's)"
            )
        else:
            for m in still:
                p = PINS[m]
                fixes.append(
                    f"motor {m.upper()} does not turn: check {p['en']} → {p['jumper']}, {p['in']} "
                    f"and the motor's leads at {p['out']}"
                )
        for m in unknown:
            fixes.append(
                f"motor {m.upper()} gave no encoder pulses (and no answer whether it turned): if it turned, check "
                f"encoder {m.upper()} on {PINS[m]['enc']}; if not, the motor supply and {PINS[m]['en']}"
            )
        detail = f"{duty:g} % pulses, driven/other encoder rise: " + ", ".join(notes)
        data = {
            "duty_pm": self.duty_pm,
            "rise_hz": {m: {"driven": round(p.own_hz, 3), "other": round(p.other_hz, 3)} for m, p in pulses.items()},
            "faults": {m: p.faults for m, p in pulses.items() if p.faults},
        }
        return CheckResult("motors", FAIL if fixes else PASS, detail, fixes, data)

    def _motors_by_eye(self):
        """No encoders: the operator says whether each half-sphere turned (the jumpers cannot be seen)."""
        self._stop_and_settle()
        fixes = []
        answers = {}
        for index, motor in enumerate(MOTORS):
            self._pulse(index)
            answers[motor] = self.ask(
                Question(f"turned_{motor}", f"did motor {motor.upper()}'s half-sphere (and only it) turn, gently?")
            )
            self._stop_and_settle()
        if all(a is False for a in answers.values()):
            fixes.append("neither motor turns: switch on the motor supply (the L298N's +12 V and GND)")
        else:
            for motor, answer in answers.items():
                p = PINS[motor]
                if answer is False:
                    fixes.append(
                        f"motor {motor.upper()} did not turn gently on its own: check {p['en']} → {p['jumper']} "
                        f"(jumper removed), {p['in']} and the motor's leads at {p['out']}"
                    )
        if any(a is None for a in answers.values()):
            return CheckResult("motors", SKIPPED, "no answer whether the half-spheres turned")
        detail = f"{self.duty_pm / 10:g} % pulses, no encoders: judged by eye (remove the ENA/ENB jumpers yourself)"
        return CheckResult("motors", FAIL if fixes else PASS, detail, fixes, {"duty_pm": self.duty_pm})

    def _offer_to_save(self, changes):
        """Set and save `changes` ({key: (old, new)}) once the operator permits it; whether they were."""
        self.changes.update(changes)
        listed = ", ".join(f"{k} {old} → {new}" for k, (old, new) in changes.items())
        if not self.ask(Question("save_config", f"save {listed} to the rig's EEPROM?", confirm=True, healthy=True)):
            return False
        rig = self.rig
        for key, (_, new) in changes.items():
            rig.config_set(key, new)
        rig.tel_rate(self.tel_ms / 1000.0)  # TEL_RATE sets tel_ms: save the user's, not the check's
        try:
            rig.config_save()
        finally:
            rig.tel_rate(CHECK_TEL_S)
        self.saved = True
        return True

    # ---------------------------------------------------------------- direction

    def check_direction(self):
        rig = self.rig
        inverts = {m: rig.config_get(f"invert_{m}") for m in MOTORS}
        self._stop_and_settle()
        try:
            up = spin_up(self.rig, DIRECTION_HZ, SPINUP_TIMEOUT_S)
        except DeviceFault as exc:
            self._stop_and_settle()
            fix = f"the rig latched a fault spinning at {DIRECTION_HZ:g} Hz: {exc}"
            return CheckResult("direction", FAIL, "no gentle spin", [fix], {"invert": dict(inverts)})
        answers = {}
        for motor in MOTORS:
            M = motor.upper()
            answers[motor] = self.ask(
                Question(
                    f"topspin_{motor}",
                    f"half-sphere {M} (motor {M}) turns gently for topspin: "
                    "does its top move forward, towards the court?",
                )
            )
        self._stop_and_settle()
        data = {"spin_hz": DIRECTION_HZ, "ready": up.ready, "invert": dict(inverts)}
        if any(a is None for a in answers.values()):
            return CheckResult("direction", SKIPPED, "no answer to the direction questions", [], data)
        wrong = [m for m, a in answers.items() if not a]
        if not wrong:
            return CheckResult("direction", PASS, "both half-spheres turn the right way for topspin", [], data)
        changes = {f"invert_{m}": (inverts[m], 1 - inverts[m]) for m in wrong}
        saved = self._offer_to_save(changes)
        fixes = []
        for m in wrong:
            key, (old, new) = f"invert_{m}", changes[f"invert_{m}"]
            leads = f"motor {m.upper()}'s leads at {PINS[m]['out']}"
            if saved:
                fixes.append(
                    f"half-sphere {m.upper()} turned the wrong way: saved {key} = {new} "
                    f"(or swap {leads} and `rig config set {key} {old} --save`)"
                )
            else:
                fixes.append(
                    f"half-sphere {m.upper()} turns the wrong way: `rig config set {key} {new} --save` (or swap {leads})"
                )
        data.update(changes={k: new for k, (_, new) in changes.items()}, saved=bool(saved))
        detail = f"wrong way for topspin: half-sphere {', '.join(m.upper() for m in wrong)}"
        return CheckResult("direction", FAIL, detail, fixes, data)

    # ---------------------------------------------------------------- pulses per revolution

    def check_ppr(self):
        """Each half-sphere turned HAND_TURNS times by hand: its encoder must read as many (enc_ppr right)."""
        if not self.hello.encoders:
            return CheckResult("ppr", SKIPPED, "no encoders (enc_ppr 0): nothing counts the turns")
        ppr = self.rig.config_get("enc_ppr")
        self._stop_and_settle()
        if not self.tel.wait_for_rest():
            return CheckResult("ppr", SKIPPED, "the half-spheres never came to rest: run `rig check --only encoders`")
        read = {}
        for index, motor in enumerate(MOTORS):
            M = motor.upper()
            question = Question(
                f"hand_{motor}",
                f"turn half-sphere {M} by hand through {HAND_TURNS} full turns, steadily (about one a second; "
                "a chalk mark helps), then answer y (n: skip)",
                healthy=None,
            )
            turned, turns, queued = self.tel.turns_while(lambda: self.ask(question), index)
            if turned is None:
                return CheckResult(
                    "ppr", SKIPPED, "no answer: turn each half-sphere by hand with `rig check --only ppr`"
                )
            if not turned:
                return CheckResult("ppr", SKIPPED, f"half-sphere {M} not turned (answered n)")
            if queued >= HAND_MAX_SAMPLES:
                return CheckResult(
                    "ppr", SKIPPED, f"half-sphere {M}: answer within {HAND_MAX_SAMPLES * CHECK_TEL_S:g} s"
                )
            if turns < HAND_MIN_TURNS:
                return CheckResult(
                    "ppr",
                    SKIPPED,
                    f"encoder {M} read no turn of half-sphere {M}: turn it steadily, about one turn a second, "
                    "and answer y once it has turned",
                )
            read[motor] = turns
        data = {"enc_ppr": ppr, "hand_turns": HAND_TURNS, "read_turns": {m: round(t, 2) for m, t in read.items()}}
        detail = f"encoders read A {read['a']:.1f}, B {read['b']:.1f} turns for your {HAND_TURNS} (enc_ppr {ppr})"
        implied = {m: ppr * t / HAND_TURNS for m, t in read.items()}
        off = [m for m, t in read.items() if abs(t / HAND_TURNS - 1) > HAND_TOLERANCE]
        if not off:
            return CheckResult("ppr", PASS, detail, [], data)
        data["implied_ppr"] = {m: round(p, 1) for m, p in implied.items()}
        from spinrig.protocol import config_key

        limits = config_key("enc_ppr")
        slots = round(sum(implied.values()) / len(implied))
        agree = len(off) == len(MOTORS) and max(implied.values()) <= (1 + HAND_TOLERANCE / 2) * min(implied.values())
        if agree and limits.min < slots <= limits.max and slots != ppr:
            saved = self._offer_to_save({"enc_ppr": (ppr, slots)})
            data.update(changes={"enc_ppr": slots}, saved=saved)
            told = f"saved enc_ppr = {slots}" if saved else f"`rig config set enc_ppr {slots} --save`"
            fix = (
                f"both encoders give about {slots} pulses per turn, not enc_ppr {ppr} (every speed read "
                f"{slots / ppr:.2g}× the truth): {told} (or count the disc's slots)"
            )
            return CheckResult("ppr", FAIL, detail, [fix], data)
        fixes = [
            f"encoder {m.upper()} gives about {implied[m]:.0f} pulses per turn, not enc_ppr {ppr}: one enc_ppr "
            f"serves both, so fit motor {m.upper()} a disc with {ppr} slots (or count its slots again)"
            for m in off
        ]
        return CheckResult("ppr", FAIL, detail, fixes, data)

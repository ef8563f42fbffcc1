"""Motor plants: Timer1 duty decoding, L298N direction logic, first-order speed, faults, ball."""

import math

import pytest
from emulator_support import (
    COM1A0,
    COM1A1,
    COM1B1,
    DDRB,
    DEFAULT_DEADBAND,
    DEFAULT_NO_LOAD_HZ,
    DEFAULT_TAU_S,
    IN1,
    IN2,
    IN3,
    IN4,
    OCR1A,
    PB1,
    PB2,
    PORTB,
    TCCR1A,
    TCCR1B,
    steady_hz,
)

pytestmark = pytest.mark.emulator

COAST_TAU_S, BRAKE_TAU_S = 1.0, 0.1


def motors(rig):
    return rig.status()["motors"]


def last_duty_event(rig, motor):
    events = [e for e in rig.drain_events() if e["ev"] == "duty" and e["motor"] == motor]
    assert events, f"no duty event for motor {motor}"
    return events[-1]


@pytest.mark.parametrize(
    "wgm, top, ocr_a, ocr_b",
    [
        (1, None, 64, 200),  # phase correct 8-bit (analogWrite's mode), TOP 0xFF
        (2, None, 100, 511),  # phase correct 9-bit
        (3, None, 1000, 1),  # phase correct 10-bit
        (5, None, 128, 0),  # fast 8-bit
        (6, None, 300, 150),  # fast 9-bit
        (7, None, 512, 1023),  # fast 10-bit
        (8, 1000, 250, 999),  # phase and frequency correct, TOP = ICR1
        (10, 2000, 1500, 10),  # phase correct, TOP = ICR1
        (14, 799, 400, 799),  # fast, TOP = ICR1 (20 kHz, 800 steps)
        (14, 799, 900, 0),  # OCR above TOP: always on
    ],
)
def test_duty_is_ocr_over_top_in_every_pwm_mode(probe, rig, wgm, top, ocr_a, ocr_b):
    probe.write(DDRB, PB1 | PB2)
    probe.timer1(wgm, COM1A1 | COM1B1, top=top, ocr_a=ocr_a, ocr_b=ocr_b)
    fixed_top = {1: 255, 2: 511, 3: 1023, 5: 255, 6: 511, 7: 1023}.get(wgm, top)
    m = motors(rig)
    assert m["a"]["en_duty"] == pytest.approx(min(1.0, ocr_a / fixed_top))
    assert m["b"]["en_duty"] == pytest.approx(min(1.0, ocr_b / fixed_top))
    assert m["a"]["pwm"] == {"wgm": wgm, "com": 2, "top": fixed_top, "ocr": ocr_a, "source": "pwm"}


@pytest.mark.parametrize("wgm", [9, 11, 15])
def test_modes_with_ocr1a_as_top_drive_channel_b(probe, rig, wgm):
    probe.write(DDRB, PB2)
    probe.timer1(wgm, COM1B1, ocr_a=1000, ocr_b=333)
    assert motors(rig)["b"]["en_duty"] == pytest.approx(0.333)


def test_inverting_and_toggle_outputs(probe, rig):
    probe.write(DDRB, PB1 | PB2)
    probe.timer1(14, COM1A1 | COM1A0 | COM1B1 | 0x10, top=999, ocr_a=250, ocr_b=100)
    m = motors(rig)
    assert m["a"]["en_duty"] == pytest.approx(1 - 250 / 999) and m["b"]["en_duty"] == pytest.approx(1 - 100 / 999)
    probe.write(TCCR1A, COM1A0 | 0x02)  # toggle OC1A on compare, mode 14: a 50 % square wave
    assert motors(rig)["a"]["en_duty"] == pytest.approx(0.5)


def test_analogwrite_0_and_255_clear_com_and_leave_the_port_bit_in_charge(probe, rig):
    probe.write(DDRB, PB1 | PB2)
    probe.timer1(1, COM1A1 | COM1B1, ocr_a=128, ocr_b=128)
    assert motors(rig)["a"]["en_duty"] == pytest.approx(128 / 255)
    # analogWrite(9, 255): COM1A1 cleared, OCR1A stale, digitalWrite(9, HIGH)
    probe.write(TCCR1A, COM1B1 | 0x01)
    probe.write(PORTB, PB1)
    m = motors(rig)
    assert m["a"]["en_duty"] == 1.0 and m["a"]["pwm"]["source"] == "port" and m["a"]["pwm"]["ocr"] == 128
    # analogWrite(10, 0): COM1B1 cleared, digitalWrite(10, LOW)
    probe.write(TCCR1A, 0x01)
    m = motors(rig)
    assert m["b"]["en_duty"] == 0.0 and m["b"]["pwm"]["source"] == "port"


def test_no_output_without_ddr_or_with_the_timer_stopped(probe, rig):
    probe.timer1(14, COM1A1 | COM1B1, top=799, ocr_a=400, ocr_b=400)
    assert motors(rig)["a"]["en_duty"] == 0.0  # pins still inputs: the enable pull-downs win
    probe.write(DDRB, PB1 | PB2)
    assert motors(rig)["a"]["en_duty"] == pytest.approx(400 / 799)
    probe.write(TCCR1B, 0x18)  # WGM13:12 kept, CS12:0 = 0: timer stopped
    assert motors(rig)["a"]["en_duty"] == 0.0


@pytest.mark.parametrize(
    "port_d, dir_a, dir_b, duty_a, duty_b",
    [
        (IN1 | IN3, "fwd", "fwd", 1.0, 1.0),
        (IN2 | IN4, "rev", "rev", -1.0, -1.0),
        (IN1 | IN2 | IN4, "brake", "rev", 0.0, -1.0),
        (IN3, "brake", "fwd", 0.0, 1.0),  # IN1 = IN2 = low with EN high: brake too
    ],
)
def test_direction_pins_follow_the_l298n_truth_table(probe, rig, port_d, dir_a, dir_b, duty_a, duty_b):
    probe.enable_outputs()
    probe.write(PORTB, PB1 | PB2)
    probe.directions(port_d)
    m = motors(rig)
    assert (m["a"]["dir"], m["b"]["dir"]) == (dir_a, dir_b)
    assert (m["a"]["duty"], m["b"]["duty"]) == (duty_a, duty_b)


def test_enable_low_coasts_whatever_the_direction_pins_say(probe, rig):
    probe.enable_outputs()
    probe.directions(IN1 | IN4)
    m = motors(rig)
    assert m["a"]["dir"] == m["b"]["dir"] == "coast" and m["a"]["duty"] == 0.0


def start_motor_a(probe, rig, duty_permille, top=999):
    """Fast PWM, TOP = ICR1: the duty starts with the last write (TCCR1B); returns its event."""
    rig.trace(True)
    probe.enable_outputs()
    probe.directions(IN1)
    probe.timer1(14, COM1A1, top=top, ocr_a=duty_permille * (top + 1) // 1000)
    return last_duty_event(rig, "a")


def test_speed_after_one_time_constant_is_63_percent_of_steady(probe, rig):
    event = start_motor_a(probe, rig, 530)
    assert event["duty"] == pytest.approx(0.53, abs=1e-3) and event["dir"] == "fwd"
    target = steady_hz(event["duty"])
    assert target == pytest.approx(12.5, rel=2e-3)
    rig.wait_until(event["t"] + DEFAULT_TAU_S)
    status = rig.status()
    hz, elapsed = status["motors"]["a"]["hz"], status["t"] - event["t"]
    # status comes a moment after the wait ends (more so on a busy machine): compare at the
    # time actually elapsed, which is one time constant or a little more
    assert elapsed >= DEFAULT_TAU_S
    assert hz == pytest.approx(target * (1 - math.exp(-elapsed / DEFAULT_TAU_S)), rel=1e-6)
    assert hz / target >= 1 - math.exp(-1)
    assert status["motors"]["a"]["target_hz"] == pytest.approx(target, rel=1e-9)


def test_inside_the_deadband_the_shaft_does_not_turn(probe, rig):
    start_motor_a(probe, rig, int(DEFAULT_DEADBAND * 1000) - 10)
    rig.wait_sim(1.0)
    a = motors(rig)["a"]
    assert a["duty"] > 0 and a["hz"] == 0.0 and a["target_hz"] == 0.0


def test_coast_and_brake_decay_with_their_time_constants(probe, rig):
    start_motor_a(probe, rig, 1000)
    rig.wait_sim(1.0)
    probe.write(PORTB, 0)
    probe.write(TCCR1A, 0x02)  # COM off, EN low: coast
    assert_decays(rig, "coast", COAST_TAU_S, 0.5)
    probe.write(PORTB, PB1)
    probe.directions(IN1 | IN2)  # EN high, IN1 = IN2: brake
    assert_decays(rig, "brake", BRAKE_TAU_S, 0.2)


def assert_decays(rig, state, tau_s, duration_s):
    """Since the last duty event (which must enter `state`), w = w0 e^(-t/tau)."""
    event = last_duty_event(rig, "a")
    assert event["dir"] == state
    rig.wait_until(event["t"] + duration_s)
    status = rig.status()
    dt = status["t"] - event["t"]
    assert status["motors"]["a"]["hz"] == pytest.approx(event["hz"] * math.exp(-dt / tau_s), rel=1e-6)


def test_motor_b_is_weaker_and_mounted_mirrored(probe, rig):
    probe.enable_outputs()
    probe.write(PORTB, PB1 | PB2)
    probe.directions(IN1 | IN3)
    rig.wait_sim(4.0)  # 16 time constants: steady
    a, b = motors(rig)["a"], motors(rig)["b"]
    assert a["hz"] == pytest.approx(DEFAULT_NO_LOAD_HZ[0], rel=1e-5)
    assert b["hz"] == pytest.approx(DEFAULT_NO_LOAD_HZ[1], rel=1e-5)
    assert a["spin_hz"] == a["hz"] and b["spin_hz"] == -b["hz"]


def test_plant_options_change_the_model(make_rig):
    from emulator_support import Probe

    rig = make_rig(no_load_hz=(20.0, 10.0), tau=(0.1, 0.5), deadband=(0.0, 0.2))
    probe = Probe(rig.port)
    probe.enable_outputs()
    probe.write(PORTB, PB1 | PB2)
    probe.directions(IN1 | IN3)
    rig.wait_sim(3.0)
    m = motors(rig)
    probe.close()
    assert m["a"]["hz"] == pytest.approx(20.0, rel=1e-6) and m["b"]["hz"] == pytest.approx(10.0, rel=1e-2)
    assert m["a"]["params"]["tau_s"] == 0.1 and m["b"]["params"]["deadband"] == 0.2


def test_supply_sag_lowers_the_drive(probe, rig):
    probe.enable_outputs()
    probe.write(PORTB, PB1)
    probe.directions(IN1)
    rig.inject("sag", factor=0.5)
    status = rig.status()
    assert status["supply"] == 0.5 and status["faults"]["supply"] == 0.5
    assert status["motors"]["a"]["target_hz"] == pytest.approx(steady_hz(0.5), rel=1e-9)
    rig.wait_sim(3.0)
    assert motors(rig)["a"]["hz"] == pytest.approx(steady_hz(0.5), rel=1e-4)
    rig.clear("sag")
    assert motors(rig)["a"]["target_hz"] == pytest.approx(DEFAULT_NO_LOAD_HZ[0])


def test_stalled_shaft_stops_at_once_and_restarts_when_cleared(probe, rig):
    probe.enable_outputs()
    probe.write(PORTB, PB1 | PB2)
    probe.directions(IN1 | IN3)
    rig.wait_sim(0.5)
    rig.inject("stall", motor="b")
    m = motors(rig)
    assert m["b"]["hz"] == 0.0 and m["b"]["stalled"] and m["b"]["faults"] == ["stall"]
    assert m["a"]["hz"] > 10 and not m["a"]["stalled"]
    rig.wait_sim(0.3)
    assert motors(rig)["b"]["hz"] == 0.0
    rig.clear("stall", motor="b")
    rig.wait_sim(0.3)
    assert motors(rig)["b"]["hz"] > 5


def test_ball_pulls_the_spin_frame_speeds_together(make_rig):
    from emulator_support import Probe

    k = 4.0
    rig = make_rig(ball=k)
    probe = Probe(rig.port)
    probe.enable_outputs()
    probe.write(PORTB, PB1)  # only A driven: the ball drags B along, mirrored
    probe.directions(IN1)
    rig.wait_sim(1.0)
    probe.write(PORTB, 0)  # both coasting now
    first = rig.status()
    rig.wait_sim(0.3)
    second = rig.status()
    probe.close()
    dt = second["t"] - first["t"]
    sa0, sb0 = first["motors"]["a"]["spin_hz"], first["motors"]["b"]["spin_hz"]
    sa1, sb1 = second["motors"]["a"]["spin_hz"], second["motors"]["b"]["spin_hz"]
    assert sb0 > 1.0 and first["motors"]["b"]["hz"] < 0  # B turns backwards in its own frame
    # coasting both at tau_c: the mean decays at 1/tau_c, the difference at 2k + 1/tau_c
    assert (sa1 + sb1) == pytest.approx((sa0 + sb0) * math.exp(-dt / COAST_TAU_S), rel=1e-5)
    assert (sa1 - sb1) == pytest.approx((sa0 - sb0) * math.exp(-dt * (2 * k + 1 / COAST_TAU_S)), rel=1e-4)


def test_without_a_ball_the_motors_are_independent(probe, rig):
    probe.enable_outputs()
    probe.write(PORTB, PB1)
    probe.directions(IN1)
    rig.wait_sim(1.0)
    assert motors(rig)["b"]["hz"] == 0.0


def test_ocr_register_address_is_watched(probe, rig):
    """A bare OCR1A update (what a controller does every tick) changes the duty at once."""
    probe.write(DDRB, PB1)
    probe.timer1(14, COM1A1, top=799, ocr_a=100)
    probe.write16(OCR1A, 700)
    assert motors(rig)["a"]["en_duty"] == pytest.approx(700 / 799)


def test_a_hand_turns_the_shaft_through_its_turns_then_stops_it(probe, rig):
    probe.enable_outputs()
    probe.write(PORTB, PB2)  # B driven forward all along: a hand on A does not touch it
    probe.directions(IN3)
    rig.wait_sim(0.5)
    before = motors(rig)
    started = rig.hand("a", -3, 1.5)["t"]  # backwards: a hand turns either way
    rig.wait_sim(0.75)
    status = rig.status()
    during = status["motors"]["a"]
    assert during["hz"] == pytest.approx(-2.0, rel=1e-6)
    # unpaced, the rig runs on between two commands: the hand's time is counted from its start
    assert during["hand_left_s"] == pytest.approx(1.5 - (status["t"] - started), abs=1e-6)
    rig.wait_sim(1.0)
    after = motors(rig)
    assert after["a"]["hz"] == 0.0 and after["a"]["hand_left_s"] == 0.0
    # the hand reaches its pace within HAND_TAU_S = 10 ms: at 2 Hz that lags 0.02 turns
    assert after["a"]["turns"] - before["a"]["turns"] == pytest.approx(-3 + 0.02, abs=1e-3)
    assert after["b"]["turns"] - before["b"]["turns"] > 10 and after["b"]["dir"] == "fwd"


def test_a_hand_overpowers_a_gentle_drive_and_lets_it_go_again(probe, rig):
    probe.enable_outputs()
    probe.write(PORTB, PB1)
    probe.directions(IN1)
    rig.wait_sim(1.0)
    driven_hz = motors(rig)["a"]["hz"]
    rig.hand("a", 1, 1.0)
    rig.wait_sim(0.5)
    assert motors(rig)["a"]["hz"] == pytest.approx(1.0, rel=1e-6)
    rig.wait_sim(0.5 + 5 * DEFAULT_TAU_S)
    assert motors(rig)["a"]["hz"] == pytest.approx(driven_hz, rel=0.02)  # the drive takes over again


@pytest.mark.parametrize("args", ["c 1 1", "a 1 0", "a 30 1", "a x 1", "a 1"])
def test_a_hand_turn_with_bad_arguments_is_refused_with_its_usage(rig, args):
    from spinrig.host.base.errors import EmulatorError

    with pytest.raises(EmulatorError, match="usage: hand a|b"):
        rig.command(f"hand {args}")

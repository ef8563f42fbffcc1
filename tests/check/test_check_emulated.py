"""`rig check` through the real firmware in the emulated rig: a healthy rig passes, each wiring
fault fails its own check with its fix, alone and two at a time, and a found reversal is saved."""

from __future__ import annotations

import itertools
import json

import pytest
from check_support import Operator, rig, run_check

from spinrig.protocol import catalog

pytestmark = pytest.mark.emulator

CHECKS = ("link", "encoders", "valve", "motors", "direction", "ppr")
REQUIRES = {
    "valve": ("encoders",),
    "motors": ("encoders",),
    "direction": ("encoders", "motors"),
    "ppr": ("encoders", "motors"),
}

# wiring fault -> the check it fails and words its fix must contain
FAULTS = {
    "enable_jumper_a": ("motors", "remove the ENA jumper"),
    "enable_jumper_b": ("motors", "remove the ENB jumper"),
    "reversed_a": ("direction", "saved invert_a = 1"),
    "reversed_b": ("direction", "saved invert_b = 0"),
    "dead_encoder_a": ("motors", "encoder A never counts"),
    "dead_encoder_b": ("motors", "encoder B never counts"),
    "noisy_encoder_a": ("encoders", "pull-up from D2"),
    "noisy_encoder_b": ("encoders", "pull-up from D3"),
    "encoders_swapped": ("motors", "the encoder wires are swapped"),
    "no_supply": ("motors", "switch on the motor supply"),
    "valve_unheard": ("valve", "the valve did not click"),
}
# with the encoder wires swapped a noisy encoder is on the other motor's pin
SWAPPED_FIXES = {"noisy_encoder_a": "pull-up from D3", "noisy_encoder_b": "pull-up from D2"}
# a fault nobody can see while another one is there (a motor without supply shows nothing)
HIDDEN_BY = {
    "no_supply": {"enable_jumper_a", "enable_jumper_b", "dead_encoder_a", "dead_encoder_b", "encoders_swapped"},
    "dead_encoder_a": {"enable_jumper_a"},
    "dead_encoder_b": {"enable_jumper_b"},
}
# one of each kind (A and B alike apart from their pins, which the single-fault tests cover)
KINDS = (
    "enable_jumper_a",
    "reversed_b",
    "dead_encoder_a",
    "noisy_encoder_b",
    "encoders_swapped",
    "no_supply",
    "valve_unheard",
)


def assert_found(run, faults, checks=CHECKS):
    """Every fault fails its check with its fix, or is masked; nothing else fails, no other fix."""
    results = run.results()
    assert tuple(results) == checks, run.stdout
    failing = {name for name, result in results.items() if result == "FAIL"}
    swapped = "encoders_swapped" in faults
    expected_words = [SWAPPED_FIXES.get(f, FAULTS[f][1]) if swapped else FAULTS[f][1] for f in faults]
    for fault, words in zip(faults, expected_words):
        check = FAULTS[fault][0]
        hidden = any(fault in HIDDEN_BY.get(other, ()) for other in faults)
        skipped = results[check] == "SKIPPED" and any(results[r] == "FAIL" for r in REQUIRES.get(check, ()))
        if not (hidden or skipped):
            assert results[check] == "FAIL", f"{fault}: {run.stdout}"
            assert any(words in fix for fix in run.result(check)["fixes"]), f"{fault}: {run.stdout}"
    assert failing <= {FAULTS[f][0] for f in faults}, run.stdout
    for fix in run.fixes():
        assert any(words in fix for words in expected_words), f"unexpected fix {fix!r}"
    assert run.code == (3 if failing else 0), run.stderr


def test_a_healthy_rig_passes_every_check(make_rig, env):
    emu = make_rig()
    run = run_check(emu, "--yes", "--json", env=env, operator=Operator(emu))
    assert run.code == 0, run.stderr
    assert run.results() == dict.fromkeys(CHECKS, "PASS")
    assert run.report["assumed"] == [] and run.report["changes"] == {}
    assert [q for q, _ in run.asked] and all(seen for _, seen in run.asked)


def test_a_healthy_rig_passes_with_the_answers_from_a_pipe_or_assumed_by_yes(make_rig, env):
    emu = make_rig()
    piped = rig(emu, "check", "--yes", "--json", env=env, stdin="y\ny\ny\n")  # valve click, topspin A, B
    assert piped.returncode == 0, piped.stderr
    report = json.loads(piped.stdout)
    assert report["passed"] and report["assumed"] == []
    # ... and the first hand turn, which the ended pipe leaves unanswered: nobody turned anything
    assert piped.stderr.count("\n? ") + piped.stderr.startswith("? ") == 4
    ppr = next(c for c in report["checks"] if c["name"] == "ppr")
    assert ppr["result"] == "SKIPPED" and "rig check --only ppr" in ppr["detail"]
    closed = rig(emu, "check", "--yes", "--json", "--only", "direction", env=env, stdin="")
    assert closed.returncode == 0, closed.stderr
    assert json.loads(closed.stdout)["assumed"] == ["topspin_a", "topspin_b"]


@pytest.mark.parametrize("fault", FAULTS)
def test_each_wiring_fault_fails_its_check_with_its_fix(make_rig, env, fault):
    emu = make_rig(wiring=(fault,))
    assert_found(run_check(emu, "--yes", "--json", env=env, operator=Operator(emu)), [fault])


@pytest.mark.slow
@pytest.mark.parametrize("pair", list(itertools.combinations(KINDS, 2)), ids="+".join)
def test_two_wiring_faults_each_fail_their_check_or_are_masked(make_rig, env, pair):
    # no wiring fault is the ppr check's (each single fault runs it above): the pairs leave it out,
    # saving the coast to rest after the direction spin and the hand turns
    wiring_checks = tuple(c for c in CHECKS if c != "ppr")
    emu = make_rig(wiring=pair)
    only = ("--only", ",".join(wiring_checks))
    assert_found(run_check(emu, "--yes", "--json", *only, env=env, operator=Operator(emu)), pair, wiring_checks)


def spin_directions(emu, env):
    """`rig spin -10 --until-ready`, then which way each half-sphere turns (ball frame, + = topspin)."""
    spun = rig(emu, "spin", "-10", "--until-ready", "--json", env=env)
    assert spun.returncode == 0, spun.stderr
    motors = emu.status()["motors"]  # STOPped on exit: the shafts coast on the way they turned
    return motors["a"]["spin_hz"], motors["b"]["spin_hz"]


def test_a_reversed_motor_the_encoder_cannot_see_is_found_from_the_answer_and_saved(make_rig, env):
    emu = make_rig(wiring=("reversed_a",))
    a_before, b_before = spin_directions(emu, env)
    assert a_before > 1 and b_before < -1  # the loop locks on |speed|: A gives topspin for backspin
    emu.wait_sim(6.0)  # both shafts coast to a standstill
    run = run_check(emu, "--yes", "--json", env=env, operator=Operator(emu))
    assert run.result("direction")["result"] == "FAIL"
    assert run.report["changes"] == {"invert_a": 1} and run.report["saved"]
    a_after, b_after = spin_directions(emu, env)
    assert a_after < -1 and b_after < -1


def test_without_yes_a_declined_save_writes_nothing(make_rig, env):
    emu = make_rig(wiring=("reversed_b",))
    operator = Operator(emu, permit=lambda question: "fire the valve" in question)
    run = run_check(emu, "--json", env=env, operator=operator)
    assert run.code == 3
    direction = run.result("direction")
    assert not direction["saved"] and "`rig config set invert_b 0 --save`" in direction["fixes"][0]
    shown = rig(emu, "config", "get", "invert_b", "--json", env=env)
    assert json.loads(shown.stdout)["value"] == 1


def test_ctrl_c_at_a_question_stops_the_spinning_motors_at_once(make_rig, env):
    emu = make_rig()
    run = run_check(emu, "--yes", "--only", "direction", env=env, operator=Operator(emu, interrupt="topspin"))
    assert run.code == 130, run.stderr
    assert "interrupted: motors stopped" in run.stderr
    # STOP ramps the duty down through the slew limit (full scale in 1000 / slew_pm_s seconds);
    # the lease (lease_ms) would take far longer, so a standstill by then is the STOP's doing
    ramp_s = 1000 / catalog.config_key("slew_pm_s").default
    assert ramp_s + 0.05 < catalog.config_key("lease_ms").default / 1000
    emu.wait_sim(ramp_s + 0.05)
    motors = emu.status()["motors"]
    assert motors["a"]["duty"] == 0 and motors["b"]["duty"] == 0


@pytest.mark.parametrize("fault", [None, "no_supply"])
def test_without_encoders_the_operator_judges_the_motors(make_rig, env, fault):
    emu = make_rig(wiring=(fault,) if fault else (), ppr=0)
    run = run_check(emu, "--yes", "--json", env=env, operator=Operator(emu))
    assert run.result("encoders")["result"] == "SKIPPED"
    if fault is None:
        assert run.code == 0 and run.result("motors")["result"] == run.result("direction")["result"] == "PASS"
    else:
        assert_found(run, [fault])

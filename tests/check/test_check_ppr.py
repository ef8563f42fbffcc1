"""`rig check`'s ppr check on the emulated rig: the operator turns each half-sphere by hand, and an
enc_ppr that does not match the encoder discs is found, named with the right value and saved."""

from __future__ import annotations

import json

import pytest
from check_support import Operator, rig, run_check

pytestmark = pytest.mark.emulator


def test_turns_counted_by_hand_match_the_configured_ppr(make_rig, env):
    emu = make_rig()
    before = {m: emu.status()["motors"][m]["turns"] for m in "ab"}
    run = run_check(emu, "--yes", "--json", "--only", "ppr", env=env, operator=Operator(emu))
    assert run.code == 0, run.stderr
    ppr = run.result("ppr")
    assert ppr["result"] == "PASS", ppr
    turned = {m: emu.status()["motors"][m]["turns"] - before[m] for m in "ab"}
    for m in "ab":  # what the encoder read is what the hand did, within the estimate's few edges
        assert turned[m] == pytest.approx(3, abs=0.05)
        assert ppr["read_turns"][m] == pytest.approx(turned[m], abs=0.15)


def test_a_hand_that_miscounts_a_little_still_passes(make_rig, env):
    emu = make_rig()
    run = run_check(
        emu, "--yes", "--json", "--only", "ppr", env=env, operator=Operator(emu, hand_turns=lambda n: n + 0.4)
    )
    assert run.result("ppr")["result"] == "PASS" and run.code == 0


def test_discs_with_twice_the_slots_are_found_and_the_right_ppr_saved(make_rig, env):
    emu = make_rig(ppr=20, disc=40)
    run = run_check(emu, "--yes", "--json", env=env, operator=Operator(emu))
    assert run.code == 3, run.stderr
    assert {name: result for name, result in run.results().items() if result != "PASS"} == {"ppr": "FAIL"}
    ppr = run.result("ppr")
    assert ppr["implied_ppr"]["a"] == pytest.approx(40, rel=0.05) and ppr["implied_ppr"]["b"] == pytest.approx(
        40, rel=0.05
    )
    fix = ppr["fixes"][0]
    assert "about 40 pulses per turn, not enc_ppr 20" in fix and "saved enc_ppr = 40" in fix
    assert "every speed read 2× the truth" in fix  # 40 edges a turn counted as 20: twice the speed
    assert run.report["changes"] == {"enc_ppr": 40} and run.report["saved"]
    shown = rig(emu, "config", "get", "enc_ppr", "--json", env=env)
    assert json.loads(shown.stdout)["value"] == 40
    again = run_check(emu, "--yes", "--json", "--only", "ppr", env=env, operator=Operator(emu))
    assert again.result("ppr")["result"] == "PASS" and again.code == 0


def test_without_yes_a_declined_save_names_the_command_and_writes_nothing(make_rig, env):
    emu = make_rig(ppr=20, disc=10)
    operator = Operator(emu, permit=lambda question: "EEPROM" not in question)
    run = run_check(emu, "--json", "--only", "ppr", env=env, operator=operator)
    assert run.code == 3
    ppr = run.result("ppr")
    assert not ppr["saved"] and "`rig config set enc_ppr 10 --save`" in ppr["fixes"][0]
    shown = rig(emu, "config", "get", "enc_ppr", "--json", env=env)
    assert json.loads(shown.stdout)["value"] == 20


def test_a_half_sphere_not_turned_skips_the_check_and_fails_nothing(make_rig, env):
    emu = make_rig()
    declined = run_check(emu, "--json", "--only", "ppr", env=env, operator=Operator(emu, hand_turns=lambda n: None))
    assert declined.result("ppr")["result"] == "SKIPPED" and "not turned" in declined.result("ppr")["detail"]
    assert declined.code == 0
    # `yes y | rig check --yes`: every question answered y, and nobody at the half-spheres
    said_yes = rig(emu, "check", "--yes", "--json", "--only", "ppr", env=env, stdin="y\n" * 8)
    assert said_yes.returncode == 0, said_yes.stderr
    ppr = json.loads(said_yes.stdout)["checks"][0]
    assert ppr["result"] == "SKIPPED" and "read no turn" in ppr["detail"]


def test_an_ended_stdin_is_no_turn_even_with_yes(make_rig, env):
    emu = make_rig()
    closed = rig(emu, "check", "--yes", "--json", "--only", "ppr", env=env, stdin="")
    report = json.loads(closed.stdout)
    assert closed.returncode == 0 and report["assumed"] == []
    assert report["checks"][0]["result"] == "SKIPPED"


def test_without_encoders_there_is_nothing_to_count(make_rig, env):
    emu = make_rig(ppr=0)
    run = run_check(emu, "--yes", "--json", "--only", "ppr", env=env, operator=Operator(emu))
    assert run.result("ppr")["result"] == "SKIPPED" and "no encoders" in run.result("ppr")["detail"]

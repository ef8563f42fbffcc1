"""`rig check`'s operator: answers from a terminal or a pipe, what --yes grants and what it assumes."""

import io

from spinrig.host.cli.check import Operator
from spinrig.host.device.bringup import Question

SEEN = Question("topspin_a", "does its top move forward?")
SAVE = Question("save_config", "save invert_a 0 → 1?", confirm=True)


def operator(answers, yes=False):
    err = io.StringIO()
    return Operator(yes, stdin=io.StringIO(answers), stderr=err), err


def test_each_line_answers_one_question_and_the_question_is_a_line_of_its_own():
    ask, err = operator("y\nn\n")
    assert ask(SEEN) is True
    assert ask(SEEN) is False
    assert err.getvalue().splitlines() == ["? does its top move forward? [y/n]"] * 2


def test_yes_grants_permissions_without_asking_but_still_asks_what_the_operator_sees():
    ask, err = operator("n\n", yes=True)
    assert ask(SAVE) is True
    assert ask(SEEN) is False
    assert "save" not in err.getvalue()


def test_with_yes_an_ended_stdin_assumes_what_a_healthy_rig_shows_and_lists_it():
    ask, _ = operator("", yes=True)
    assert ask(SEEN) is True
    assert ask.assumed == ["topspin_a"]


def test_without_yes_an_ended_stdin_answers_nothing_and_refuses_permissions():
    ask, _ = operator("")
    assert ask(SEEN) is None
    assert ask(SAVE) is False
    assert ask.assumed == []


def test_an_unclear_answer_is_asked_again():
    ask, err = operator("maybe\nyes\n")
    assert ask(SEEN) is True
    assert "answer y or n" in err.getvalue()


def test_a_request_to_act_is_never_assumed_even_with_yes():
    hand = Question("hand_a", "turn half-sphere A by hand through 3 full turns", healthy=None)
    ask, _ = operator("", yes=True)
    assert ask(hand) is None
    assert ask.assumed == []

"""Protocols as data: the built-ins are the same parts in another order; bad orders are refused."""

from __future__ import annotations

import pytest

from fastsegm.protocols.protocol import Extract, Fit, InstallOnlineRPN, Protocol
from fastsegm.protocols.registry import (OOS, OURS, OURS_SERIAL, get_protocol, protocol_names,
                                         register_protocol, unregister_protocol)

ALL = ("rpn", "detection", "segmentation")
HEADS = ("detection", "segmentation")


def test_builtin_protocols_follow_the_spec_table():
    assert {"ours", "ours_serial", "oos"} <= set(protocol_names())
    assert OURS.steps == (Extract(ALL), Fit(ALL)) and OURS.test_proposals == "online"
    assert OURS_SERIAL.steps == (Extract(("rpn",)), Fit(("rpn",)), InstallOnlineRPN(),
                                 Extract(HEADS, "online", "extraction_serial"), Fit(HEADS))
    assert OURS_SERIAL.test_proposals == "online"
    assert OOS.steps == (Extract(HEADS), Fit(HEADS)) and OOS.test_proposals == "pretrained"
    assert OOS.fitted_modules == HEADS and OURS.fitted_modules == ALL


def test_shared_steps_are_those_before_the_first_fit():
    # One pass serves the sweep; Serial's second pass depends on the RPN fitted at each n_B.
    assert OURS.shared_steps == (Extract(ALL),) and OURS.per_n_B_steps == (Fit(ALL),)
    assert OURS_SERIAL.shared_steps == (Extract(("rpn",)),)
    assert OURS_SERIAL.per_n_B_steps[2] == Extract(HEADS, "online", "extraction_serial")


def test_steps_normalise_module_order_and_name_their_cache():
    step = Extract(("segmentation", "rpn"))
    assert step.modules == ("rpn", "segmentation") and step.label == "extraction_rpn-segmentation"
    assert OURS_SERIAL.describe_steps()[3] == "extraction_serial: detection+segmentation (online RPN proposals)"


@pytest.mark.parametrize("steps, test_proposals, message", [
    ((Fit(ALL), Extract(ALL)), "online", "before any pass sampled"),
    ((Extract(ALL), InstallOnlineRPN(), Fit(ALL)), "online", "no On-line RPN has been fitted"),
    ((Extract(("rpn",)), Fit(("rpn",)), Extract(HEADS, "online"), Fit(HEADS)), "online", "no On-line RPN is installed"),
    ((Extract(("rpn", "segmentation")), Fit(("rpn", "segmentation"))), "online", "never fits the detection"),
    ((Extract(HEADS), Fit(HEADS)), "online", "never fits it"),
    ((Extract(ALL), Fit(HEADS)), "pretrained", "never fits them"),
    ((Extract(ALL), Extract(HEADS), Fit(ALL)), "online", "sampled twice"),
    ((Extract(ALL), Fit(ALL), Fit(HEADS)), "online", "fitted twice"),
    ((Extract(HEADS), Fit(HEADS)), "sideways", "test_proposals"),
])
def test_impossible_orders_are_refused(steps, test_proposals, message):
    with pytest.raises(ValueError, match=message):
        Protocol("bad", steps, test_proposals)


@pytest.mark.parametrize("kwargs, message", [
    ({"modules": ("rpn", "mask")}, "modules must be"),
    ({"modules": ()}, "modules must be"),
    ({"modules": ALL, "proposals": "gt"}, "proposals must be"),
    ({"modules": ALL, "phase": "finetune"}, "phase must be"),
])
def test_bad_steps_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Extract(**kwargs)


def test_registry_adds_finds_and_guards_names():
    mine = Protocol("test_mine", (Extract(HEADS), Fit(HEADS)), "pretrained", "a team's protocol")
    try:
        assert register_protocol(mine) is mine and get_protocol("test_mine") is mine
        assert get_protocol(mine) is mine and "test_mine" in protocol_names()
        other = Protocol("test_mine", (Extract(ALL), Fit(ALL)), "online")
        with pytest.raises(ValueError, match="already registered"):
            register_protocol(other)
        assert register_protocol(other, replace=True) is other
    finally:
        unregister_protocol("test_mine")
    with pytest.raises(ValueError, match=r"unknown protocol 'test_mine'; registered: \["):
        get_protocol("test_mine")
    with pytest.raises(ValueError, match="expects a Protocol"):
        register_protocol("ours")

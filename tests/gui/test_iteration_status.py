"""The iteration panel's status line after an update whose least squares took no step."""

from __future__ import annotations

from hrt_gui.gui.panels.iteration_controller import stall_note


def test_the_status_says_when_the_update_was_solved_again_or_repeats_the_last_drive() -> None:
    assert "solved again towards the test's largest error" in stall_note({"stall_minimax": "used"})
    for state in ("no gain", "not tried"):
        assert "the drive repeats the last one" in stall_note({"stall_minimax": state})
    assert stall_note({}) == ""

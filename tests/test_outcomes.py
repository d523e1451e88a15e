"""One vocabulary for how an action ended (``memory.outcome.Outcome``): the words
on disk stay the words, and what a pre-emption makes of an action is decided by
priorities, never by a behaviour's or an action's name."""

import numpy as np
import pytest

from behaviors.base import PRIORITY_AVOID, PRIORITY_TELEOP, ActionResult, ActionSet, Behaviour, MotionRequest, Status
from brain.loop import Brain
from memory.clock import ManualClock
from memory.dataset import DatasetWriter, read_dataset
from memory.outcome import BLOCKED_OUTCOMES, Outcome
from memory.store import Memory
from tests.test_brain_loop import ScriptedBody


def test_the_words_are_those_the_datasets_hold():
    assert [o.value for o in Outcome] == ["done", "timeout", "stalled", "obstacle", "stopped", "preempted"]
    assert {o for o in Outcome if o.blocked} == BLOCKED_OUTCOMES == {"stalled", "obstacle"}


def test_a_dataset_writes_and_reads_the_same_text(tmp_path):
    with DatasetWriter(tmp_path / "d") as writer:
        for outcome in Outcome:
            writer.record(np.zeros((4, 4, 3), np.uint8), 1.0, (0.0, 0.0, 0.0), "move", outcome)
    rows = (tmp_path / "d" / "log.csv").read_text().splitlines()[1:]
    assert [row.split(",")[7] for row in rows] == [o.value for o in Outcome]
    records = read_dataset(tmp_path / "d").records
    assert [r.outcome for r in records] == list(Outcome) and all(type(r.outcome) is str for r in records)


def test_an_action_result_refuses_a_word_outside_the_vocabulary():
    assert ActionResult(MotionRequest("move", 500.0), "obstacle", 0.0, 0.0, 0.0, 1.0).outcome is Outcome.OBSTACLE
    with pytest.raises(ValueError, match="crashed"):
        ActionResult(MotionRequest("move", 500.0), "crashed", 0.0, 0.0, 0.0, 1.0)


class Wish(Behaviour):
    """Asks once for ``request`` (as soon as ``armed``)."""

    def __init__(self, name, request=None):
        super().__init__(name)
        self.wish, self.armed = request, request is not None

    def update(self):
        if self.armed and self.request is None:
            self.request, self.armed = self.wish, False
        return Status.RUNNING


@pytest.mark.parametrize("priority, outcome", [(PRIORITY_AVOID, Outcome.OBSTACLE),
                                               (PRIORITY_TELEOP, Outcome.PREEMPTED)])
def test_what_a_preemption_makes_of_an_action_goes_by_the_preempting_priority(priority, outcome):
    clock = ManualClock()
    memory = Memory(clock)
    interrupter = Wish("bumper")  # neither named "avoid" nor asking for "obstacle"
    brain = Brain(clock, memory, ScriptedBody(clock, memory), safety=[interrupter], period_s=0.1)
    brain.set_mode("training", [Wish("task", ActionSet.thesis().request("move", "task"))])
    brain.cycle()
    clock.advance(0.5)
    interrupter.request = MotionRequest("reverse", -100.0, 0.0, priority, "bumper")
    brain.cycle()
    assert brain.results[0].request.action == "move" and brain.results[0].outcome is outcome

"""The behaviour lifecycle as py_trees means it, kept by the Brain: setup and
shutdown around a mode, terminate(new_status) before the status changes, a
pre-empted behaviour ends INVALID; and a cycle that overruns names its stage."""

import pytest

from behaviors.base import ActionSet, Behaviour, Status
from brain.loop import Brain
from memory import names
from memory.clock import ManualClock, VirtualClock
from memory.store import Memory
from tests.test_brain_loop import ScriptedBody


class Scripted(Behaviour):
    """Runs (asking to move) until told to succeed; notes every lifecycle call."""

    def __init__(self, name="scripted", update_s=0.0, clock=None):
        super().__init__(name)
        self.calls = []
        self.finish = False
        self.update_s = update_s
        self.clock = clock

    def setup(self):
        self.calls.append("setup")

    def initialise(self):
        self.calls.append("initialise")

    def update(self):
        if self.update_s:
            self.clock.sleep(self.update_s)
        if self.finish:
            return Status.SUCCESS
        self.request = self.request or ActionSet.thesis().request("move", self.name)
        return Status.RUNNING

    def terminate(self, new_status):
        self.calls.append(("terminate", self.status, new_status))

    def shutdown(self):
        self.calls.append("shutdown")


def brain_on(clock):
    memory = Memory(clock)
    return Brain(clock, memory, ScriptedBody(clock, memory), period_s=0.1), memory


def test_terminate_sees_the_old_status_and_the_new_one():
    behaviour = Scripted()
    assert behaviour.tick() is Status.RUNNING
    behaviour.finish = True
    assert behaviour.tick() is Status.SUCCESS
    assert behaviour.calls == ["initialise", ("terminate", Status.RUNNING, Status.SUCCESS)]
    assert behaviour.request is None


def test_a_mode_pre_empted_by_the_next_ends_invalid_and_is_let_go():
    clock = ManualClock()
    brain, _memory = brain_on(clock)
    first, second = Scripted("first"), Scripted("second")
    brain.set_mode("training", [first])
    brain.cycle()
    assert first.status is Status.RUNNING and brain.running is not None
    brain.set_mode("teleop", [second])
    assert first.status is Status.INVALID and "pre-empted" in first.reason
    assert first.calls == ["setup", "initialise", ("terminate", Status.RUNNING, Status.INVALID), "shutdown"]
    assert second.calls == ["setup"]
    brain.shutdown()
    assert second.calls == ["setup", "shutdown"]  # never ticked: nothing to terminate, but let go
    assert brain.mode == "idle" and brain.mode_behaviours == []


def test_the_brain_shutdown_lets_every_behaviour_go():
    clock = ManualClock()
    memory = Memory(clock)
    safety, task = Scripted("safety"), Scripted("task")
    brain = Brain(clock, memory, ScriptedBody(clock, memory), safety=[safety], period_s=0.1)
    assert safety.calls == ["setup"]
    brain.set_mode("training", [task])
    brain.cycle()
    brain.shutdown()
    assert task.calls[-2:] == [("terminate", Status.RUNNING, Status.INVALID), "shutdown"]
    assert safety.calls[-1] == "shutdown"


def test_an_overrunning_cycle_names_the_stage_that_took_the_time():
    clock = VirtualClock()
    with clock.participant():
        brain, memory = brain_on(clock)
        brain.set_mode("training", [Scripted(update_s=0.25, clock=clock)])
        brain.cycle()
        overrun = memory.latest(names.BRAIN_OVERRUN).value
        assert brain.overruns == 1
        assert overrun["stage"] == "behaviours" and overrun["stage_ms"] == pytest.approx(250.0)
        assert overrun["cycle_ms"] >= 250.0 and overrun["period_ms"] == 100.0

        def control_commands():
            clock.sleep(0.3)

        brain.mode_behaviours[0].update_s = 0.0
        brain.cycle(control_commands)
        overrun = memory.latest(names.BRAIN_OVERRUN).value
        assert brain.overruns == 2 and overrun["stage"] == "control_commands" and overrun["stage_ms"] == pytest.approx(300.0)


def test_a_cycle_within_its_period_is_no_overrun():
    clock = VirtualClock()
    with clock.participant():
        brain, memory = brain_on(clock)
        brain.set_mode("training", [Scripted()])
        brain.run(max_cycles=20)
    assert brain.overruns == 0 and memory.latest(names.BRAIN_OVERRUN) is None

"""The soak benchmark's fault plan (scripts/bench_soak.py): seeded, every kind, spaced."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "bench_soak.py"


@pytest.fixture(scope="module")
def soak_script():
    spec = importlib.util.spec_from_file_location("bench_soak", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules["bench_soak"] = module
    spec.loader.exec_module(module)
    yield module
    sys.modules.pop("bench_soak", None)


def test_the_plan_is_seeded_spaced_and_has_every_kind(soak_script):
    plan = soak_script.fault_plan(60.0, seed=4)
    assert plan == soak_script.fault_plan(60.0, seed=4)
    assert plan != soak_script.fault_plan(60.0, seed=5)
    assert {f.kind for f in plan} == set(soak_script.KINDS)
    low, high = soak_script.GAP_S
    times = [f.at_s for f in plan]
    assert all(low <= b - a <= high for a, b in zip(times, times[1:]))
    assert times[-1] < 60.0 * 60.0
    for fault in plan:
        shortest, longest = soak_script.DURATIONS_S[fault.kind]
        assert shortest <= fault.duration_s <= longest


def test_each_kind_comes_up_evenly(soak_script):
    plan = soak_script.fault_plan(120.0, seed=1)
    counts = [sum(1 for f in plan if f.kind == kind) for kind in soak_script.KINDS]
    assert max(counts) - min(counts) <= 1

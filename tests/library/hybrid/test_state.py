"""The Regulator's explicit state: a frozen record, a pure step, snapshot / restore / replay to the bit, and the
one field list that the Regulator's record, the batch engine's rows and the C kernel are declared from."""

from __future__ import annotations

import json
import math

import pytest

import pgr
from pgr.app.cli import main
from pgr.library.errors import PgrError
from pgr.library.hybrid.regulator import Regulator, RegulatorState, regulator_step
from pgr.library.hybrid.state import FIELDS, KERNEL_ARGS, RESULT_ROWS, ROWS
from pgr.library.simulation.batch import _Lanes

#: the complete strategy on the Chapter 6 car from Fig. 5.5's start: a stall, a manoeuvre, PGR-O again
SCENARIO = "car-complete"


def _drive(reg: Regulator, model, pose, t0: float, steps: int, h: float = 0.01):
    """``steps`` samples of a simulated robot: the commands and the poses they were made for."""
    out = []
    for k in range(steps):
        t = t0 + k * h
        cmd = reg.step(t, pose)
        out.append((t, pose, cmd))
        if cmd.status != "driving":
            break
        pose = model.step(*pose, cmd.u1, cmd.u2, h)
    return out


def _bits(cmd) -> tuple:
    return (cmd.t, cmd.u1, cmd.u2, cmd.u2_command, cmd.turn_rate, cmd.lyapunov, cmd.local_pose, str(cmd.status),
            cmd.message, tuple(json.dumps(e.to_dict(), sort_keys=True) for e in cmd.events))  # fmt: skip


def test_a_snapshot_taken_in_a_manoeuvre_replays_to_the_bit():
    sc = pgr.load_scenario(SCENARIO)
    reg = sc.regulator()
    start = sc.start
    run = _drive(reg, sc.model, start, 0.0, 60_000)
    kinds = [e.type for _, _, c in run for e in c.events]
    assert "manoeuvre" in kinds and run[-1][2].status == "converged", kinds
    # the sample at which a manoeuvre is under way, a little after it started
    k = next(i for i, (_, _, c) in enumerate(run) if any(e.type == "manoeuvre" for e in c.events)) + 50
    reg = sc.regulator()
    for t, pose, _ in run[:k]:
        reg.step(t, pose)
    saved = reg.state
    assert isinstance(saved, RegulatorState) and saved.plan is not None
    first = [_bits(reg.step(t, pose)) for t, pose, _ in run[k:]]
    assert reg.status == "converged"
    reg.state = saved  # restore
    again = [_bits(reg.step(t, pose)) for t, pose, _ in run[k:]]
    assert again == first
    assert first == [_bits(c) for _, _, c in run[k:]]  # and the same as the run that never stopped


def test_the_step_is_pure():
    sc = pgr.load_scenario("fig5-5-switching")
    reg = sc.regulator()
    config, state = reg.config, reg.state
    pose = sc.start
    for k in range(700):  # past the singular stop and the gain switch of Fig. 5.5
        before = tuple(state)
        s1, c1 = regulator_step(config, state, k * 0.01, pose)
        s2, c2 = regulator_step(config, state, k * 0.01, pose)
        assert tuple(state) == before and s1 == s2 and _bits(c1) == _bits(c2)
        state = s1
        if c1.status != "driving":
            break
        pose = sc.model.step(*pose, c1.u1, c1.u2, 0.01)
    assert state.switches >= 1 and state.gains != config.gains


def test_a_restored_state_must_be_a_state():
    reg = pgr.load_scenario("fig5-5").regulator()
    with pytest.raises(PgrError, match="RegulatorState"):
        reg.state = {"status": "driving"}
    saved = reg.state
    reg.step(0.0, (-4.0, 3.0, 5 * math.pi / 6))
    reg.state = saved
    assert reg.state.t0 is None and reg.state.last_heading is None


def test_the_state_logs_as_json():
    sc = pgr.load_scenario(SCENARIO)
    reg = sc.regulator()
    run = _drive(reg, sc.model, sc.start, 0.0, 1500)
    d = reg.state.to_dict()
    assert set(d) == set(RegulatorState._fields)
    json.dumps(d, allow_nan=False)
    assert d["gains"] == sc.gains.to_dict() and d["status"] in ("driving", "converged")
    assert len(run) > 1


def test_one_field_list_declares_the_regulator_the_rows_and_the_kernel():
    assert RegulatorState._fields == tuple(f.name for f in FIELDS if f.regulator)
    assert _Lanes.ARRAYS == ROWS and _Lanes.KERNEL == KERNEL_ARGS
    assert _Lanes.ARRAYS[: _Lanes.RESULTS] == RESULT_ROWS
    shared = {f.name for f in FIELDS if f.regulator and f.row}
    assert shared == {"status", "crossings", "turns", "sign", "crossings_base"}
    assert len({f.name for f in FIELDS}) == len(FIELDS)


def test_the_regulator_drives_a_scenario_to_where_pgr_run_does(tmp_path):
    """A robot loop of the scenario's Regulator and the model's exact step ends where ``pgr run`` ends."""
    sc = pgr.load_scenario(SCENARIO)
    run = _drive(sc.regulator(), sc.model, sc.start, 0.0, int(sc.duration / sc.control_period) + 1,
                 sc.control_period)  # fmt: skip
    assert main(["run", SCENARIO, "--out", str(tmp_path / "o"), "--no-figure"]) == 0
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["outcome"] == str(run[-1][2].status) == "converged"
    assert run[-1][1] == pytest.approx(tuple(summary["final_pose"]), abs=1e-12)

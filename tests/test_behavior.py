"""Behaviors (:mod:`scenarios.behavior`): actions and event-driven transitions read from
``[behavior]``, validated with the closest names, written back; each event kind on what a step
measures; the transition logic with the unloading of a dropped contact
(:mod:`compare.behavior`); hqp's unloading ramp; one closed-loop run driven by its events."""

from __future__ import annotations

import copy
import tomllib

import numpy as np
import pytest

from compare.behavior import Follower
from compare.harness import simulate
from compare.metrics import contact_switches
from compare.outputs import run_summary
from compare.timeline import events
from scenarios.behavior import (
    EVENTS,
    AfterTime,
    AtTime,
    Blocked,
    ContactBroken,
    ContactMade,
    Converged,
    Infeasible,
    Level,
    Moment,
    phases_behavior,
)
from scenarios.contacts import ForceRamp, SurfaceContact
from scenarios.errors import ScenarioError
from scenarios.kinematics import Kinematics
from scenarios.scenario import Phase, scenario_table
from scenarios.stack import State
from scenarios.toml_reader import parse_scenario

LEFT, RIGHT = "left_ankle_roll_link", "right_ankle_roll_link"

# COG over the left foot (a bounded-velocity move to its final target), then, once it has
# converged, the right foot unloaded for 0.2 s and lifted 3 cm.
LIFT = f"""
name = "lift_on_events"
robot = "g1"
duration = 2.0
dt = 0.002

[[contacts]]
frame = "{LEFT}"

[[contacts]]
frame = "{RIGHT}"

[[tasks]]
name = "balance"
kind = "com"
axes = "xy"
priority = 1
kp = 100.0
vmax = 0.15
amax = 0.3
target = {{ relative = [0.0, 0.11] }}

[[tasks]]
name = "right_foot"
kind = "position"
frame = "{RIGHT}"
priority = 2
kp = 100.0
vmax = 0.1
target = {{ relative = [0.0, 0.0, 0.03] }}

[[tasks]]
name = "posture"
kind = "posture"
priority = 3
kp = 50.0
pose = "stand"

[behavior]
initial = "shift"
unload = 0.2

[[behavior.actions]]
name = "shift"
tasks = ["balance", "posture"]

[[behavior.actions]]
name = "lift"
contacts = ["{LEFT}"]
tasks = ["balance", "right_foot", "posture"]

[[behavior.transitions]]
from = "shift"
to = "lift"
event = "converged"
task = "balance"
error = 0.005
velocity = 0.02
"""


def _raw() -> dict:
    return tomllib.loads(LIFT)


def _parse(raw: dict):
    return parse_scenario(raw, file="lift.toml")


def _moment(t=0.0, since=0.0, error=(1.0,), velocity=(0.0,), forces=None, levels=()):
    return Moment(
        t,
        since,
        lambda name: (np.array(error), np.array(velocity)),
        {} if forces is None else forces,
        levels,
    )


# -- the file form ------------------------------------------------------------------------------
def test_a_behavior_reads_and_writes_back():
    scenario = _parse(_raw())
    b = scenario.behavior
    assert b.initial == "shift" and b.unload == 0.2
    assert [a.name for a in b.actions] == ["shift", "lift"]
    assert b.action("shift").contacts is None and b.action("lift").contacts == (LEFT,)
    (tr,) = b.transitions
    assert (tr.source, tr.target) == ("shift", "lift")
    assert tr.event == Converged("balance", error=0.005, velocity=0.02)
    again = parse_scenario(tomllib.loads(scenario.to_toml()), file="lift.toml")
    assert again.behavior == b
    assert scenario_table(again) == scenario_table(scenario)
    assert again.to_toml() == scenario.to_toml()


def test_event_defaults_and_every_kind_reads_back():
    raw = _raw()
    params = {
        "at": {"time": 0.5},
        "after": {"time": 0.1},
        "converged": {"task": "balance"},
        "contact_made": {"frame": RIGHT},
        "contact_broken": {"frame": RIGHT, "force": 2.0},
        "infeasible": {"task": "right_foot"},
        "blocked": {"task": "posture"},
    }
    assert set(params) == set(EVENTS)
    raw["behavior"]["transitions"] = [
        {"from": "shift", "to": "lift", "event": kind, **p} for kind, p in params.items()
    ]
    scenario = _parse(raw)
    kinds = [tr.event for tr in scenario.behavior.transitions]
    assert kinds[2] == Converged("balance", 0.01, 0.01)
    assert kinds[3] == ContactMade(RIGHT, 10.0) and kinds[4] == ContactBroken(RIGHT, 2.0)
    assert kinds[5] == Infeasible("right_foot", 20.0)
    again = parse_scenario(tomllib.loads(scenario.to_toml()), file="lift.toml")
    assert again.behavior == scenario.behavior


@pytest.mark.parametrize(
    ("edit", "key", "words"),
    [
        (lambda r: r["behavior"].update(initial="shfit"), "behavior.initial", "'shift'"),
        (lambda r: r["behavior"].update(unload=-1.0), "behavior.unload", ">= 0"),
        (lambda r: r["behavior"].update(actions=[]), "behavior.actions", "non-empty"),
        (lambda r: r["behavior"].update(intial="shift"), "behavior.intial", "'initial'"),
        (
            lambda r: r["behavior"]["actions"][1].update(name="shift"),
            "behavior.actions[1].name",
            "no other action",
        ),
        (
            lambda r: r["behavior"]["actions"][0].update(tasks=["balanse"]),
            "behavior.actions[0].tasks",
            "'balance'",
        ),
        (
            lambda r: r["behavior"]["actions"][1].update(contacts=["left_ankle"]),
            "behavior.actions[1].contacts",
            LEFT,
        ),
        (
            lambda r: r["behavior"]["transitions"][0].update(to="lfit"),
            "behavior.transitions[0].to",
            "'lift'",
        ),
        (
            lambda r: r["behavior"]["transitions"][0].update(event="converge"),
            "behavior.transitions[0].event",
            "'converged'",
        ),
        (
            lambda r: r["behavior"]["transitions"][0].update(task="right_fot"),
            "behavior.transitions[0].task",
            "'right_foot'",
        ),
        (
            lambda r: r["behavior"]["transitions"][0].update(frame=LEFT),
            "behavior.transitions[0].frame",
            "one of the keys",
        ),
        (
            lambda r: r["behavior"]["transitions"][0].update(error=-0.1),
            "behavior.transitions[0].error",
            ">= 0",
        ),
        (
            lambda r: r["behavior"]["transitions"][0].update(event="at"),
            "behavior.transitions[0].error",
            "one of the keys",
        ),
        (
            lambda r: r.update(phases=[{"start": 0.5}]),
            "behavior",
            "not both",
        ),
    ],
)
def test_behavior_errors_name_the_key_and_the_closest_names(edit, key, words):
    raw = _raw()
    edit(raw)
    with pytest.raises(ScenarioError) as err:
        _parse(raw)
    assert err.value.key == key, str(err.value)
    assert words in str(err.value)
    assert "\n" not in str(err.value)


def test_a_contact_event_names_a_declared_frame():
    raw = _raw()
    raw["behavior"]["transitions"] = [
        {"from": "shift", "to": "lift", "event": "contact_made", "frame": "right_ankle"}
    ]
    with pytest.raises(ScenarioError) as err:
        _parse(raw)
    assert err.value.key == "behavior.transitions[0].frame" and RIGHT in str(err.value)


# -- the events ---------------------------------------------------------------------------------
def test_time_events():
    assert not AtTime(0.5).fired(_moment(t=0.498)) and AtTime(0.5).fired(_moment(t=0.5))
    assert not AfterTime(0.2).fired(_moment(t=0.6, since=0.5))
    assert AfterTime(0.2).fired(_moment(t=0.7, since=0.5))


def test_convergence_reads_error_and_velocity_norms():
    event = Converged("balance", error=0.01, velocity=0.02)
    assert event.fired(_moment(error=(0.006, 0.008), velocity=(0.01, 0.0)))
    assert not event.fired(_moment(error=(0.008, 0.008), velocity=(0.0, 0.0)))  # 0.0113
    assert not event.fired(_moment(error=(0.0, 0.0), velocity=(0.03, 0.0)))


def test_contact_events_read_the_measured_normal_force():
    made, broken = ContactMade(RIGHT, 10.0), ContactBroken(RIGHT, 1.0)
    assert not made.fired(_moment(forces={RIGHT: 9.9})) and made.fired(_moment(forces={RIGHT: 10}))
    assert broken.fired(_moment(forces={RIGHT: 0.5})) and not broken.fired(
        _moment(forces={RIGHT: 1})
    )
    # Nothing measured yet (before the first step): no contact made, none broken.
    assert not made.fired(_moment()) and not broken.fired(_moment())


def test_level_events_read_the_level_holding_the_task():
    ok = Level(("balance",), 5.0, True, False)
    ill = Level(("hand",), 50.0, True, True)
    lost = Level(("gaze",), 3.0, False, False)
    m = _moment(levels=[ok, ill, lost])
    assert not Infeasible("balance").fired(m)
    assert Infeasible("hand").fired(m) and not Infeasible("hand", cutoff=100.0).fired(m)
    assert Infeasible("gaze", cutoff=100.0).fired(m)
    assert Blocked("hand").fired(m) and not Blocked("balance").fired(m)
    assert not Infeasible("posture").fired(m) and not Blocked("posture").fired(m)  # no level


# -- transitions ----------------------------------------------------------------------------------
def test_phases_are_a_behavior_of_time_events():
    b = phases_behavior((Phase(0.5, contacts=(LEFT,)), Phase(1.0, tasks=("balance",))))
    assert [a.name for a in b.actions] == ["start", "phase 1", "phase 2"]
    assert b.initial == "start" and b.action("start").contacts is None
    assert [(t.source, t.target, t.event) for t in b.transitions] == [
        ("start", "phase 1", AtTime(0.5)),
        ("phase 1", "phase 2", AtTime(1.0)),
    ]
    first_at_zero = phases_behavior((Phase(0.0), Phase(0.3)))
    assert first_at_zero.initial == "phase 1" and len(first_at_zero.actions) == 2


def test_the_follower_chains_time_events_and_unloads_a_dropped_contact():
    raw = _raw()
    raw["behavior"]["actions"].append(
        {"name": "hold", "contacts": [LEFT], "tasks": ["balance", "posture"]}
    )
    raw["behavior"]["transitions"] += [
        {"from": "lift", "to": "hold", "event": "after", "time": 0.0},
        {"from": "hold", "to": "shift", "event": "contact_made", "frame": RIGHT},
    ]
    follower = Follower(_parse(raw), 300.0)
    load = {LEFT: 150.0, RIGHT: 180.0}
    assert not follower.advance(0.1, lambda since: _moment(0.1, since), load.get)
    # Converged: the right foot is unloaded first, the shift stays in force.
    assert follower.advance(0.5, lambda since: _moment(0.5, since, error=(0.0,)), load.get)
    assert follower.action.name == "shift"
    assert follower.ramps == {RIGHT: ForceRamp(0.5, 0.2, 180.0, 0.0)}
    assert follower.contacts() == (LEFT, RIGHT)
    assert not follower.advance(0.6, lambda since: _moment(0.6, since, error=(0.0,)), load.get)
    # The ramp's end: lift, then at once hold (after 0 s); contact made needs a force.
    assert follower.advance(0.7, lambda since: _moment(0.7, since), load.get)
    assert follower.action.name == "hold" and follower.ramps == {}
    assert follower.contacts() == (LEFT,)
    assert follower.advance(0.9, lambda since: _moment(0.9, since, forces={RIGHT: 20.0}), load.get)
    assert follower.ramps == {}  # no load ramp: [behavior] load is 0
    follower.close(1.0)
    assert [p.as_dict() for p in follower.phases] == [
        {"action": "shift", "start": 0.0, "end": 0.7, "event": "initial", "unload": 0.5},
        {"action": "lift", "start": 0.7, "end": 0.7, "event": "converged balance"},
        {"action": "hold", "start": 0.7, "end": 0.9, "event": "after 0 s"},
        {"action": "shift", "start": 0.9, "end": 1.0, "event": f"contact_made {RIGHT}"},
    ]


def test_the_unloading_ramp_bounds_the_normal_force():
    ramp = ForceRamp(1.0, 0.2, 150.0, 0.0)
    assert ramp.bound(1.0) == 150.0 and ramp.bound(1.1) == pytest.approx(75.0)
    assert ramp.bound(1.2) == pytest.approx(0.0, abs=1e-9) and ramp.bound(2.0) == 0.0
    assert ForceRamp(1.0, 0.0, 150.0, 0.0).bound(1.0) == 0.0
    up = ForceRamp(1.0, 0.2, 0.0, 300.0)
    assert up.bound(0.9) == 0.0 and up.bound(1.05) == pytest.approx(75.0) and up.bound(3) == 300
    # The ramp is part of the contact (a new structure for hqp's layouts), not of its file form.
    plain = SurfaceContact(RIGHT)
    assert plain != SurfaceContact(RIGHT, ramp=ramp)


def test_hqp_holds_an_unloading_contact_under_its_ramp():
    from hqp import HQPController

    scenario = _parse(_raw())
    robot = scenario.load_robot()
    stack = scenario.build_stack(robot)
    state = scenario.initial_state(robot)
    kin = Kinematics(robot)
    kin.update(state.q, state.v)
    stack.start(kin)
    controller = HQPController(robot)
    free = controller.compute(state, stack)
    f_right = free.contact_wrenches[RIGHT][2]
    assert f_right > 100.0
    action = scenario.behavior.action("shift")
    ramp = ForceRamp(0.0, 0.2, 200.0, 0.0)
    for t, bound in ((0.1, 100.0), (0.15, 50.0), (0.2, 0.0)):
        view = scenario.stack_for(stack, action, {RIGHT: ramp})
        cmd = controller.compute(State(state.q, state.v, t), view)
        assert cmd.contact_wrenches[RIGHT][2] <= bound + 1e-6
    assert abs(cmd.contact_wrenches[RIGHT][2]) < 1e-6
    assert cmd.contact_wrenches[LEFT][2] > 0.9 * robot.mass * 9.81


# -- a closed-loop run ----------------------------------------------------------------------------
def test_a_run_follows_its_events_and_unloads_before_the_switch():
    scenario = _parse(_raw())
    run = simulate(scenario, driver="hqp", evaluate=["hqp"], mode="closed")
    assert run.end == "completed", run.end_message
    shift, lift = run.phases
    assert shift.action == "shift" and lift.action == "lift"
    assert lift.event == "converged balance"
    assert shift.unload is not None and lift.start == pytest.approx(shift.unload + 0.2, abs=1e-9)
    assert 1.0 < shift.unload < 1.8 and lift.end == run.end_time
    k = run.t.index(lift.start)
    assert run.in_contact[k - 1] == (LEFT, RIGHT) and run.in_contact[k] == (LEFT,)
    # The unloaded foot carried (nearly) nothing when it was removed (the ramp's last step
    # allows dt/unload of its start), so the torque step is small.
    commanded = np.asarray(run.tracks["hqp"].wrenches[RIGHT])
    assert commanded[run.t.index(shift.unload) - 1][2] > 10.0
    assert commanded[k - 1][2] < 1.0
    (switch,) = contact_switches(run)
    assert switch["lift"] == [RIGHT] and switch["land"] == []
    assert switch["dtau"]["hqp"] < 10.0  # N·m (without unloading: about 25)
    summary = run_summary(run)
    assert summary["fall_time"] is None and summary["phases"][1]["event"] == "converged balance"
    marks = [(e.kind, e.tag) for e in events([run])]
    assert ("unload", "unload → lift") in marks and ("phase", "lift") in marks


def test_a_run_without_unloading_drops_the_contact_at_the_event():
    raw = copy.deepcopy(_raw())
    raw["behavior"]["unload"] = 0.0
    raw["duration"] = 0.3
    raw["behavior"]["transitions"][0] = {
        "from": "shift",
        "to": "lift",
        "event": "after",
        "time": 0.1,
    }
    raw["tasks"][1]["target"] = {"relative": [0.0, 0.0, 0.0]}
    scenario = _parse(raw)
    run = simulate(scenario, driver="hqp", evaluate=["hqp"], mode="closed")
    assert [p.action for p in run.phases] == ["shift", "lift"]
    assert run.phases[1].start == pytest.approx(0.1, abs=1e-9) and run.phases[0].unload is None


def test_an_action_sequence_claim_names_actions_of_the_behavior():
    raw = _raw()
    claim = {"kind": "action_sequence", "actions": ["shift", "lift"], "controllers": ["hqp"]}
    raw["expect"] = {"claims": [claim]}
    (parsed,) = _parse(raw).expect.claims
    assert parsed.actions == ("shift", "lift") and parsed.holds(("shift", "lift"))
    assert not parsed.holds(("shift",))
    raw["expect"]["claims"][0]["actions"] = ["shift", "lfit"]
    with pytest.raises(ScenarioError) as err:
        _parse(raw)
    assert err.value.key == "expect.claims[0].actions" and "'lift'" in str(err.value)


def test_a_contact_position_claim_names_a_declared_contact():
    raw = _raw()
    claim = {
        "kind": "contact_position",
        "contact": RIGHT,
        "point": [0.0, -0.1185],
        "max": 0.02,
        "controllers": ["hqp"],
    }
    raw["expect"] = {"claims": [claim]}
    (parsed,) = _parse(raw).expect.claims
    assert parsed.point == (0.0, -0.1185) and parsed.holds(0.01) and not parsed.holds(0.03)
    raw["expect"]["claims"][0]["contact"] = "right_ankle"
    with pytest.raises(ScenarioError) as err:
        _parse(raw)
    assert err.value.key == "expect.claims[0].contact" and RIGHT in str(err.value)
    raw["expect"]["claims"][0].update(contact=RIGHT, point=[0.0])
    with pytest.raises(ScenarioError) as err:
        _parse(raw)
    assert err.value.key == "expect.claims[0].point"


def test_crosswbc_run_writes_the_phases_and_switches(tmp_path):
    import json

    from compare.cli import main

    raw = _raw()
    raw["behavior"]["unload"] = 0.0
    raw["behavior"]["transitions"][0] = {
        "from": "shift",
        "to": "lift",
        "event": "after",
        "time": 0.1,
    }
    raw["tasks"][1]["target"] = {"relative": [0.0, 0.0, 0.0]}
    path = tmp_path / "lift.toml"
    path.write_text(_parse(raw).to_toml())
    out = tmp_path / "run.json"
    code = main(["run", str(path), "--controller", "hqp", "--duration", "0.2", "--json", str(out)])
    assert code == 0
    summary = json.loads(out.read_text())
    assert summary["end"] == "completed" and summary["fall_time"] is None
    assert [p["action"] for p in summary["phases"]] == ["shift", "lift"]
    assert summary["phases"][1]["event"] == "after 0.1 s"
    (switch,) = summary["switches"]
    assert switch["lift"] == [RIGHT] and set(switch["dtau"]) == {"hqp"}


def test_a_contact_an_action_adds_is_loaded_over_load_seconds():
    raw = _raw()
    raw["behavior"]["load"] = 0.1
    raw["behavior"]["initial"] = "lift"
    raw["behavior"]["transitions"] = [{"from": "lift", "to": "shift", "event": "at", "time": 0.5}]
    scenario = _parse(raw)
    assert scenario.behavior.load == 0.1
    again = parse_scenario(tomllib.loads(scenario.to_toml()), file="lift.toml")
    assert again.behavior == scenario.behavior
    follower = Follower(scenario, 300.0)
    assert follower.contacts() == (LEFT,)
    assert follower.advance(0.5, lambda since: _moment(0.5, since), {}.get)
    assert follower.ramps == {RIGHT: ForceRamp(0.5, 0.1, 0.0, 300.0)}
    assert not follower.advance(0.58, lambda since: _moment(0.58, since), {}.get)
    assert follower.advance(0.6, lambda since: _moment(0.6, since), {}.get)  # loaded
    assert follower.ramps == {} and follower.contacts() == (LEFT, RIGHT)

"""Free world objects (a ``mass``: a MuJoCo free joint) and the held contacts on them
(:mod:`scenarios.world`, :mod:`scenarios.contacts`): their file form and errors, the servo a
held contact's reference carries, the simulation's coordinates, the claim that the object
is held (``object_displacement``), which fails when the box slips, and the reports'
internal forces between contacts."""

from __future__ import annotations

import importlib.resources
import tomllib

import numpy as np
import pytest

from compare.claims import evaluate_claims
from compare.harness import compare_runs
from compare.outputs import summarize
from compare.report import write_report
from scenarios.contacts import PointContact, SurfaceContact
from scenarios.errors import InvalidParameter, ScenarioError
from scenarios.kinematics import Kinematics
from scenarios.sim import Simulator
from scenarios.stack import Stack
from scenarios.toml_reader import parse_scenario
from scenarios.world import WorldObject

HANDS = ("left_rubber_hand", "right_rubber_hand")
BOX = WorldObject("box", "box", (0.1, 0.2, 0.15), (0.3, 0.0, 0.85), collides=HANDS, mass=1.0)
LIBRARY = importlib.resources.files("scenarios.library").joinpath("box_squeeze.toml").read_text()


def _parse(text: str = LIBRARY):
    return parse_scenario(tomllib.loads(text), file="b.toml")


def test_free_objects_and_held_contacts_read_back_the_same():
    text = LIBRARY.replace("normal = [0.0, 1.0, 0.0]", "normal = [0.0, 1.0, 0.0]\nkp = 100.0")
    scenario = _parse(text)
    (box,) = scenario.objects
    assert box.free and box.mass == 1.0
    left = scenario.contacts[2]
    assert isinstance(left, PointContact) and left.held and (left.kp, left.kd) == (100.0, 40.0)
    again = _parse(scenario.to_toml())
    assert again.objects == scenario.objects and again.contacts == scenario.contacts


@pytest.mark.parametrize(
    ("edit", "key", "words"),
    [
        (("mass = 1.0 ", "mass = -1.0 "), "world.objects[0].mass", "> 0"),
        (("mass = 1.0 ", 'mass = "heavy" '), "world.objects[0].mass", "number"),
        (
            ('kind = "surface"', 'kind = "surface"\nkp = 1.0'),
            "contacts[0].kp",
            "only a point contact on a free object",
        ),
        (('name = "left_cop"', 'name = "left_cop"\nkp = 1.0'), "tasks[5].kp", "keys"),
        (
            (
                'kind = "point"\nobject = "box"\nnormal = [0.0, 1.0, 0.0]',
                'kind = "surface"\nobject = "box"',
            ),
            "contacts[2].kind",
            "point contact",
        ),
        (
            (
                'kind = "object_displacement"\nobject = "box"',
                'kind = "object_displacement"\nobject = "bx"',
            ),
            "expect.claims[1].object",
            "box",
        ),
    ],
)
def test_file_errors_name_the_key(edit, key, words):
    assert edit[0] in LIBRARY
    with pytest.raises(ScenarioError) as err:
        _parse(LIBRARY.replace(*edit, 1))
    assert err.value.key == key
    assert words in str(err.value) and "\n" not in str(err.value)


def test_only_a_point_contact_on_a_free_object_is_held():
    with pytest.raises(InvalidParameter, match="point contact"):
        SurfaceContact(HANDS[0], touches=BOX)
    static = WorldObject("table", "box", (0.4, 0.4, 0.6), collides=HANDS)
    with pytest.raises(InvalidParameter, match="only a contact on a free object"):
        PointContact(HANDS[0], touches=static, anchor=(0.0, 0.0, 0.0))
    with pytest.raises(InvalidParameter, match="plane is fixed"):
        WorldObject("floor2", "plane", (1.0, 1.0), mass=1.0)
    text = LIBRARY.replace("normal = [0.0, 1.0, 0.0]", "normal = [0.0, 1.0, 0.0]\nkd = 1.0")
    with pytest.raises(ScenarioError, match="only a point contact on a free object"):
        _parse(text.replace("mass = 1.0 ", ""))


def test_a_held_contact_servos_to_where_the_stack_started(g1):
    """``drift = J̇v + kp (x − x₀) + kd ẋ``, ``x₀`` taken by :meth:`Stack.start`; a stack
    that keeps the contact keeps its anchor; a contact elsewhere is the rigid one."""
    kin = Kinematics(g1)
    q0 = g1.standing_configuration()
    kin.update(q0, np.zeros(g1.nv))
    contact = PointContact(HANDS[0], touches=BOX, kp=400.0, kd=40.0)
    stack = Stack(g1, [], [contact])
    assert stack.contacts[0].anchor is None
    stack.start(kin)
    held = stack.contacts[0]
    fid = g1.frame_id(HANDS[0])
    x0 = kin.placement(fid).translation.copy()
    np.testing.assert_allclose(held.anchor, x0)
    np.testing.assert_allclose(held.drift(kin), kin.drift(fid)[:3], atol=1e-12)
    rng = np.random.default_rng(0)
    q = q0.copy()
    q[7:] += 0.05 * rng.standard_normal(g1.n)
    v = 0.3 * rng.standard_normal(g1.nv)
    kin.update(q, v)
    expected = (
        kin.drift(fid)[:3]
        + 400.0 * (kin.placement(fid).translation - x0)
        + 40.0 * kin.velocity(fid)[:3]
    )
    np.testing.assert_allclose(held.drift(kin), expected, atol=1e-12)
    assert stack.with_contacts([contact]).contacts[0] == held
    assert held.unstarted() == contact
    on_static = PointContact(HANDS[0], touches=WorldObject("t", "box", (1, 1, 1), collides=HANDS))
    np.testing.assert_array_equal(on_static.start(kin).drift(kin), kin.drift(fid)[:3])


def test_a_free_object_falls_and_its_coordinates_follow_the_robots(g1):
    far = WorldObject("ball", "sphere", (0.1,), (2.0, 0.0, 1.0), collides=HANDS, mass=0.5)
    sim = Simulator(g1, objects=[far])
    assert sim.model.nq == g1.nq + 7 and sim.model.nv == g1.nv + 6
    q0 = g1.standing_configuration()
    sim.reset(q0)
    np.testing.assert_array_equal(sim.state.q, q0)
    np.testing.assert_allclose(sim.object_position("ball"), [2.0, 0.0, 1.0])
    for _ in range(100):
        sim.step(np.zeros(g1.n))
    t = sim.time
    z = sim.object_position("ball")[2]
    assert z == pytest.approx(1.0 - 0.5 * 9.81 * t**2, abs=2e-3)  # nothing holds it
    assert sim.last_acceleration.shape == (g1.nv,)


def test_the_held_claim_fails_when_the_box_slips():
    """With μ 0.1 on the box the hands' 20 N squeeze holds 2 N of its 4.9 N per hand: the
    box slides out, and the claims that it is held and that the squeeze holds fail."""
    slippery = LIBRARY.replace("friction = 1.0\ncollides", "friction = 0.1\ncollides")
    assert slippery != LIBRARY
    scenario = _parse(slippery).with_duration(0.3)
    results = {
        r.claim.kind: r
        for r in evaluate_claims(compare_runs(scenario, controllers=["hqp"]), ["hqp"])
    }
    held = results["object_displacement"]
    assert held.measured > 0.01 and not held.holds


def test_reports_give_the_internal_forces_measured_and_commanded(tmp_path):
    """Per pair of contacts the squeeze ``½ eᵀ(f_a − f_b)``, MuJoCo's against the commanded
    one, in the summary and in both report files: the hands' pair commands the squeeze
    task's 20 N and MuJoCo measures it."""
    scenario = _parse().with_duration(0.2)
    runs = compare_runs(scenario, controllers=["hqp"])
    summary = summarize(runs, ["hqp"])
    pairs = {tuple(p["contacts"]): p for p in summary["controllers"]["hqp"]["internal_forces"]}
    assert len(pairs) == 6  # every pair of the four contacts
    hands = pairs[HANDS]
    assert hands["steps"] == runs[0].steps
    assert hands["squeeze_commanded_mean"] == pytest.approx(20.0, abs=1e-6)
    assert abs(hands["squeeze_measured_mean"] - 20.0) < 2.0
    run = runs[0]
    k = run.steps - 1
    e = run.contact_origin[HANDS[0]][k] - run.contact_origin[HANDS[1]][k]
    e /= np.linalg.norm(e)
    f = run.wrench_measured
    assert (
        hands["difference_max"]
        >= abs(0.5 * e @ (f[HANDS[0]][k][:3] - f[HANDS[1]][k][:3]) - 20.0) - 1e-6
    )
    html, md = write_report(runs, summary, tmp_path, render=False)
    for page in (html.read_text(), md.read_text()):
        assert "Internal forces" in page and "left_rubber_hand, right_rubber_hand" in page

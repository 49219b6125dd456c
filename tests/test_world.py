"""World objects and contacts off the feet (:mod:`scenarios.world`, :mod:`scenarios.contacts`):
their file form, the errors that say what to add, the MuJoCo scene they make, and the
contact model both controllers read (normal, support polygon)."""

from __future__ import annotations

import tomllib

import mujoco
import numpy as np
import pytest

import scenarios as sc
from hqp import HQPController
from scenarios.contacts import PointContact, SurfaceContact, normal_frame
from scenarios.errors import CrossWBCError, InvalidParameter, ScenarioError
from scenarios.kinematics import Kinematics
from scenarios.sim import Simulator, scene_geoms
from scenarios.support import SupportGeometry
from scenarios.toml_reader import parse_scenario
from scenarios.world import WorldObject

HAND = "left_rubber_hand"
FEET = ["left_ankle_roll_link", "right_ankle_roll_link"]
TABLE = WorldObject("table", "box", (0.4, 0.35, 0.667), (0.05, 0.4, 0.3335), collides=(HAND,))

BASE = """
name = "w"
robot = "g1"
duration = 0.1
[world]
friction = 0.9
[[world.objects]]
name = "table"
kind = "box"
size = [0.4, 0.35, 0.667]
position = [0.05, 0.4, 0.3335]
orientation = [0.0, 0.0, 0.1]
friction = 0.7
collides = ["left_rubber_hand"]
[[world.objects]]
name = "wall"
kind = "plane"
size = [2.0, 2.0]
position = [0.6, 0.0, 1.0]
orientation = [0.0, -1.5707963267948966, 0.0]
[[contacts]]
frame = "left_ankle_roll_link"
[[contacts]]
frame = "left_rubber_hand"
kind = "point"
object = "table"
[[contacts]]
frame = "right_rubber_hand"
kind = "point"
normal = [-2.0, 0.0, 0.0]
object = "wall"
[[contacts]]
frame = "right_ankle_roll_link"
sole = { x = [-0.04, 0.1], y = [-0.02, 0.02], z = -0.035 }
[[tasks]]
name = "posture"
kind = "posture"
priority = 1
"""


def _parse(text: str = BASE):
    return parse_scenario(tomllib.loads(text), file="w.toml")


def test_objects_and_contacts_read_back_the_same():
    scenario = _parse()
    table, wall = scenario.objects
    assert table.friction == 0.7 and table.collides == (HAND,) and wall.friction is None
    hand, other = scenario.contacts[1], scenario.contacts[2]
    assert hand.touches == table and hand.world_normal is None
    assert other.world_normal == (-1.0, 0.0, 0.0)  # made unit
    assert scenario.contacts[3].sole == sc.Sole(
        "right_ankle_roll_link", (-0.04, 0.1), (-0.02, 0.02), -0.035
    )
    again = parse_scenario(tomllib.loads(scenario.to_toml()), file="w.toml")
    assert again.objects == scenario.objects
    assert again.contacts == scenario.contacts


@pytest.mark.parametrize(
    ("edit", "key", "words"),
    [
        (('kind = "box"', 'kind = "bux"'), "world.objects[0].kind", "did you mean 'box'"),
        (("size = [0.4, 0.35, 0.667]", "size = [0.4, 0.35]"), "world.objects[0].size", "3"),
        (("friction = 0.7", "friction = -1.0"), "world.objects[0].friction", "μ"),
        (("position = [0.6", "colour = 1\nposition = [0.6"), "world.objects[1].colour", "keys"),
        (('object = "table"', 'object = "tabel"'), "contacts[1].object", "table"),
        (('name = "wall"', 'name = "table"'), "world.objects[1].name", "no other"),
        (
            ("normal = [-2.0, 0.0, 0.0]", "normal = [0.0, 0.0, 0.0]"),
            "contacts[2].normal",
            "non-zero",
        ),
    ],
)
def test_file_errors_name_the_key(edit, key, words):
    with pytest.raises(ScenarioError) as err:
        _parse(BASE.replace(*edit))
    assert err.value.key == key
    assert words in str(err.value) and "\n" not in str(err.value)


def test_a_surface_contact_takes_no_normal():
    with pytest.raises(InvalidParameter, match="rectangle"):
        SurfaceContact(FEET[0], world_normal=(0.0, 0.0, 1.0))


def test_bind_says_what_to_add(g1):
    with pytest.raises(CrossWBCError, match="give it the object it rests on") as err:
        PointContact(HAND).bind(g1)
    assert err.value.key == "frame"
    elsewhere = WorldObject("shelf", "box", (0.2, 0.2, 0.2), collides=("right_rubber_hand",))
    with pytest.raises(CrossWBCError, match="add 'left_rubber_hand' to the object's collides"):
        PointContact(HAND, touches=elsewhere).bind(g1)
    floorless = WorldObject("block", "box", (0.2, 0.2, 0.2))  # collides: the feet
    assert PointContact(FEET[0], touches=floorless).bind(g1).on_foot
    bound = PointContact(HAND, touches=TABLE).bind(g1)
    assert not bound.on_foot
    with pytest.raises(ScenarioError, match=r"world\.objects\[0\]\.collides"):
        _parse(
            BASE.replace('collides = ["left_rubber_hand"]', 'collides = ["left_rubber_hnd"]')
        ).check(g1)


def test_a_point_contact_normal_is_given_or_the_objects(g1):
    kin = Kinematics(g1)
    kin.update(g1.standing_configuration(), np.zeros(g1.nv))
    wall = WorldObject("wall", "plane", (1.0, 1.0), orientation=(0.0, -np.pi / 2, 0.0))
    on_wall = PointContact(HAND, touches=wall.__class__(**{**wall.__dict__, "collides": (HAND,)}))
    np.testing.assert_allclose(on_wall.normal(kin), [-1.0, 0.0, 0.0], atol=1e-12)
    given = PointContact(HAND, touches=TABLE, world_normal=(0.0, 1.0, 1.0))
    np.testing.assert_allclose(given.normal(kin), [0.0, 2**-0.5, 2**-0.5])
    R = normal_frame(np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(R, np.eye(3))
    for n in ([1.0, 0.0, 0.0], [0.3, -0.4, 0.866]):
        R = normal_frame(np.array(n) / np.linalg.norm(n))
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
    # A foot keeps its frame's orientation (the soles' rows are unchanged).
    foot = SurfaceContact(FEET[0]).bind(g1)
    np.testing.assert_array_equal(foot.rotation(kin), kin.placement(g1.frame_id(FEET[0])).rotation)


def test_the_support_polygon_is_the_feets(g1):
    kin = Kinematics(g1)
    kin.update(g1.standing_configuration(), np.zeros(g1.nv))
    feet = [SurfaceContact(f).bind(g1) for f in FEET]
    hand = PointContact(HAND, touches=TABLE).bind(g1)
    alone = SupportGeometry(feet, scale=0.8, facets=4).region(kin)
    both = SupportGeometry([*feet, hand], scale=0.8, facets=4).region(kin)
    np.testing.assert_array_equal(both.vertices, alone.vertices)
    assert both.height == alone.height
    np.testing.assert_array_equal(both.friction, alone.friction)


def test_hqp_cone_rows_follow_the_contact_normal(g1):
    """Level 0 on a hand against a wall: the unilateral row is n·f ≥ f_min along the wall's
    normal, whatever the hand frame's orientation."""
    wall = WorldObject(
        "wall", "plane", (1.0, 1.0), orientation=(0.0, -np.pi / 2, 0.0), collides=(HAND,)
    )
    contacts = [*(SurfaceContact(f) for f in FEET), PointContact(HAND, touches=wall, min_force=5.0)]
    stack = sc.Stack(g1, [sc.ComTask("c")], contacts)
    state = sc.State(g1.standing_configuration(), np.zeros(g1.nv), 0.0)
    cmd = HQPController(g1).compute(state, stack)
    f = cmd.contact_wrenches[HAND][:3]
    assert -f[0] >= 5.0 - 1e-6  # pushed out of the wall (normal −x)
    assert np.hypot(f[1], f[2]) <= 1.0 * -f[0] + 1e-6


def test_the_scene_collides_objects_with_the_links_they_name(g1):
    hand = PointContact(HAND, touches=TABLE).bind(g1)
    block = WorldObject("block", "box", (0.3, 0.14, 0.05), (0.0, -0.1185, 0.025))
    geoms, spheres = scene_geoms(g1, [TABLE, block], [hand], 1.0)
    assert spheres == ((g1.links_of(HAND)[0], (0.0415, 0.003, 0.0)),)
    assert geoms[0].spheres == (0,) and geoms[0].bodies == () and geoms[0].friction == 1.0
    assert geoms[0].size == (0.2, 0.175, 0.3335) and geoms[0].quaternion == (1.0, 0.0, 0.0, 0.0)
    assert set(geoms[1].feet) == set(FEET)
    sim = Simulator(g1, objects=[TABLE, block], contacts=[hand])
    m = sim.model
    table = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "table")
    sphere = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "contact_sphere_0")
    assert m.geom_contype[table] & m.geom_conaffinity[sphere]
    touching = [g for g in range(m.ngeom) if m.geom_contype[table] & m.geom_conaffinity[g]]
    assert touching == [sphere]  # the hand's meshes do not: its contact sphere stands for it
    floor_only = Simulator(g1).model
    assert floor_only.ngeom == m.ngeom - 3  # the two objects and the sphere, nothing else


def test_measured_wrench_of_a_hand_on_a_table(g1):
    """MuJoCo's contact force on the hand's link, summed and world-aligned, pushes it up,
    inside the table's friction cone (the robot, unactuated, slides: friction acts)."""
    hand = PointContact(HAND, touches=TABLE).bind(g1)
    sim = Simulator(g1, objects=[TABLE], contacts=[hand])
    q = g1.standing_configuration()
    q[2] -= 0.004  # the hand's sphere 4 mm into the table (and the feet into the floor)
    sim.reset(q)
    kin = Kinematics(g1)
    kin.update(q, np.zeros(g1.nv))
    origin = kin.placement(g1.frame_id(HAND)).translation
    w = sim.contact_wrenches({HAND: origin})[HAND]
    assert w[2] > 0.0
    assert np.hypot(w[0], w[1]) <= 1.0 * w[2] * (1 + 1e-9)  # the table's μ: the world's here


def test_a_python_stack_with_a_hand_on_a_table_reads_back_with_its_table(g1):
    feet = [SurfaceContact(f) for f in FEET]
    hand = PointContact(HAND, touches=TABLE, friction=0.8, min_force=10.0)
    stack = sc.Stack(g1, [sc.ComTask("c")], [*feet, hand])
    again = parse_scenario(tomllib.loads(stack.to_toml(name="lean", duration=0.1)))
    assert again.objects == (TABLE,)
    assert again.contacts[2] == hand
    state = sc.State(g1.standing_configuration(), np.zeros(g1.nv), 0.0)
    np.testing.assert_array_equal(
        HQPController(g1).compute(state, stack).tau,
        HQPController(g1).compute(state, again.build_stack(g1)).tau,
    )


def test_a_contact_load_claim_names_declared_contacts():
    claim = '[expect]\n[[expect.claims]]\nkind = "contact_load"\ncontacts = ["{}"]\nmin = 0.1\ncontrollers = ["hqp"]\n'
    ok = _parse(BASE + claim.format(HAND))
    assert ok.expect.claims[0].contacts == (HAND,) and ok.expect.claims[0].stat == "min"
    with pytest.raises(ScenarioError) as err:
        _parse(BASE + claim.format("left_rubber_hnd"))
    assert err.value.key == "expect.claims[0].contacts" and HAND in str(err.value)

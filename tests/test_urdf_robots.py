"""Robots from a URDF: feet and soles from the collision geometry, a standing configuration on
the floor, MuJoCo floor contacts, scenario-file keys, and one-line errors (issue 29 §1).

The robots: the built-ins by path, edited copies of them (soles from their geometry), a biped
the tests write themselves (box, sphere, cylinder and ASCII-STL feet), and iCub and Romeo from
example-robot-data (COLLADA meshes, which MuJoCo cannot read).
"""

from __future__ import annotations

import functools
import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial import ConvexHull

import scenarios as sc
from analytic import NullSpaceController
from compare.cli import main as cli_main
from compare.harness import simulate
from hqp import HQPController
from scenarios.errors import CrossWBCError, InvalidInput, ScenarioError, UnknownFrame
from scenarios.feet import inscribed_rectangle
from scenarios.meshes import read_mesh
from scenarios.mjcf import FLOOR_BIT
from scenarios.robot_files import robots_dir
from scenarios.toml_reader import load_scenario, parse_scenario

from .biped import FEET, FOOT, FOOT_DROP, STAND, biped_urdf, write_biped
from .helpers import random_state, robot_named
from .test_twin import test_dynamics_and_kinematics_agree as _twin_agrees

ICUB = "icub_description/robots/icub_reduced.urdf"
ROMEO = "romeo_description/urdf/romeo_small.urdf"


@functools.cache
def _biped(feet: str = "box", sole_frames: bool = False, folder: str = "") -> sc.Robot:
    path = write_biped(Path(folder), feet, sole_frames=sole_frames)  # folder: one per test
    return sc.load_robot(urdf=path, standing=STAND)


@pytest.fixture
def biped(tmp_path):
    return _biped("box", folder=str(tmp_path))


def _floor_geoms(robot: sc.Robot) -> dict[str, int]:
    """``{body: number of its geoms that collide with the floor}`` in the MuJoCo model."""
    m = robot.mj_model
    out: dict[str, int] = {}
    for g in range(m.ngeom):
        if m.geom_bodyid[g] != 0 and m.geom_contype[g] & FLOOR_BIT:
            name = m.body(m.geom_bodyid[g]).name
            out[name] = out.get(name, 0) + 1
    return out


def _lowest_contact(robot: sc.Robot, q: np.ndarray) -> tuple[float, list[np.ndarray]]:
    """The lowest foot contact point (z, m) and each sole frame's z axis at ``q``."""
    data = robot.pin_model.createData()
    pin.framesForwardKinematics(robot.pin_model, data, q)
    lowest, normals = math.inf, []
    for foot in robot.feet:
        oMf = data.oMf[robot.frame_id(foot.frame)]
        points = foot.contact_points() @ oMf.rotation.T + oMf.translation
        lowest = min(lowest, float(points[:, 2].min()))
        normals.append(oMf.rotation[:, 2])
    return lowest, normals


def _edited_copy(tmp_path: Path, name: str) -> Path:
    """A copy of a built-in robot's URDF, one comment longer, beside the original (so that
    its package:// meshes resolve the same)."""
    original = robot_named(name).urdf_path
    copy = tmp_path / original.name
    copy.write_text(original.read_text() + "\n<!-- edited by a test -->\n")
    return copy


# -- the built-in robots by path --------------------------------------------------------------
@pytest.mark.parametrize("name", ["g1", "talos", "talos_full"])
def test_a_builtin_urdf_by_path_is_the_builtin(name):
    builtin = robot_named(name)
    by_path = sc.load_robot(urdf=builtin.urdf_path)
    assert by_path.name == builtin.name
    assert by_path.feet == builtin.feet and by_path.soles == builtin.soles
    assert by_path.armature == builtin.armature
    assert by_path.poses.keys() == builtin.poses.keys()
    for pose in builtin.poses:
        np.testing.assert_array_equal(by_path.poses[pose], builtin.poses[pose])
    np.testing.assert_array_equal(
        by_path.standing_configuration(), builtin.standing_configuration()
    )
    np.testing.assert_array_equal(by_path.pin_model.armature, builtin.pin_model.armature)
    for attr in ("geom_pos", "geom_size", "geom_contype", "body_mass", "dof_armature"):
        np.testing.assert_array_equal(
            getattr(by_path.mj_model, attr), getattr(builtin.mj_model, attr)
        )
    # The same torques from both controllers on the same (moving) state.
    q, v = random_state(builtin, np.random.default_rng(3), speed=0.3)
    q[:7] = builtin.standing_configuration()[:7]
    state = sc.State(q, v, 0.0)
    for controller in (NullSpaceController, HQPController):
        taus = []
        for robot in (builtin, by_path):
            stack = sc.Stack(
                robot,
                [*sc.balance_tasks(priority=1), sc.PostureTask("posture", priority=2)],
                [sc.SurfaceContact(f) for f in robot.soles],
            )
            kin = sc.Kinematics(robot)
            kin.update(q, v)
            stack.start(kin)
            taus.append(controller(robot).compute(state, stack).tau)
        np.testing.assert_array_equal(taus[0], taus[1])


def test_an_edited_copy_of_g1_gets_g1s_soles_from_its_spheres(tmp_path):
    g1 = robot_named("g1")
    copy = sc.load_robot(urdf=_edited_copy(tmp_path, "g1"))
    assert copy.name == "g1_29dof_rev_1_0" and copy.armature == {}  # not the built-in
    assert [f.frame for f in copy.feet] == list(g1.soles)
    for foot in copy.feet:
        built = g1.soles[foot.frame]
        assert foot.own_spheres  # the URDF's four spheres hold up the sole
        np.testing.assert_allclose(
            [*foot.sole.x, *foot.sole.y, foot.sole.z], [*built.x, *built.y, built.z], atol=1e-12
        )
    np.testing.assert_allclose(
        copy.standing_configuration(g1.pose("stand")), g1.standing_configuration(), atol=1e-12
    )
    assert _floor_geoms(copy) == {b: 4 for b in g1.soles}


def test_an_edited_copy_of_talos_gets_soles_from_its_foot_mesh(tmp_path):
    talos = robot_named("talos")
    copy = sc.load_robot(urdf=_edited_copy(tmp_path, "talos"))
    assert [f.frame for f in copy.feet] == ["left_sole_link", "right_sole_link"]
    for foot in copy.feet:
        built = talos.soles[foot.frame]
        assert not foot.own_spheres and foot.body.startswith("leg_")
        # The mesh's underside: within 1 cm of the hand-set rectangle, 0.4 mm under the frame.
        edges = np.array([*foot.sole.x, *foot.sole.y])
        np.testing.assert_allclose(edges, [*built.x, *built.y], atol=0.01)
        assert -0.001 < foot.sole.z < 0.0
    assert _floor_geoms(copy) == {"leg_left_6_link": 4, "leg_right_6_link": 4}
    q = copy.standing_configuration()
    lowest, _ = _lowest_contact(copy, q)
    assert abs(lowest) < 1e-12 and q[2] > 1.0


# -- any URDF: the biped ------------------------------------------------------------------------
EXPECTED_SOLES = {  # (x half-length, y half-width) of each kind of foot
    "box": (FOOT[0] / 2, FOOT[1] / 2),
    "mesh": (FOOT[0] / 2, FOOT[1] / 2),
    "spheres": (FOOT[0] / 2 - 0.01, FOOT[1] / 2 - 0.01),  # the studs' centres
    "cylinder": (FOOT[1] / 2 / math.sqrt(2),) * 2,  # the square inside the disc
}


@pytest.mark.parametrize("feet", FEET)
def test_a_biped_gets_soles_a_standing_pose_and_foot_collisions(tmp_path, feet):
    robot = _biped(feet, folder=str(tmp_path))
    assert [f.frame for f in robot.feet] == ["l_foot", "r_foot"]  # not the hands
    half_x, half_y = EXPECTED_SOLES[feet]
    for foot in robot.feet:
        np.testing.assert_allclose(
            [*foot.sole.x, *foot.sole.y, foot.sole.z],
            [-half_x, half_x, -half_y, half_y, -FOOT_DROP - FOOT[2] / 2],
            atol=1e-9,
        )
        assert foot.own_spheres == (feet == "spheres")
    q = robot.standing_configuration()
    lowest, normals = _lowest_contact(robot, q)
    assert abs(lowest) < 1e-12  # on the floor, not at base z = 0
    for n in normals:
        np.testing.assert_allclose(n, [0, 0, 1], atol=1e-12)  # flat
    assert _floor_geoms(robot) == {"l_foot": 4, "r_foot": 4}
    _twin_agrees(robot)


def test_the_sole_frame_nearest_the_sole_is_the_contact_frame(tmp_path):
    robot = _biped("box", sole_frames=True, folder=str(tmp_path))
    assert [f.frame for f in robot.feet] == ["l_sole", "r_sole"]
    sole = robot.soles["l_sole"]
    np.testing.assert_allclose([*sole.x, *sole.y, sole.z], [-0.1, 0.1, -0.05, 0.05, 0], atol=1e-9)
    named = sc.load_robot(urdf=robot.urdf_path, feet=["l_foot", "r_foot"], standing=STAND)
    assert [f.frame for f in named.feet] == ["l_foot", "r_foot"]  # named, and pointing up


def test_a_foot_without_an_upward_frame_gets_one(tmp_path):
    # The feet's frames point down (as on iCub): a sole frame is added, aligned with the world
    # in the neutral pose at the sole's centre.
    robot = sc.load_robot(urdf=write_biped(tmp_path, "box", flipped=True), standing=STAND)
    assert [f.frame for f in robot.feet] == ["l_foot_sole", "r_foot_sole"]
    sole = robot.soles["l_foot_sole"]
    np.testing.assert_allclose([*sole.x, *sole.y, sole.z], [-0.1, 0.1, -0.05, 0.05, 0], atol=1e-9)
    upright = _biped("box", folder=str(tmp_path))
    np.testing.assert_allclose(
        robot.standing_configuration(), upright.standing_configuration(), atol=1e-12
    )
    assert _floor_geoms(robot) == {"l_foot": 4, "r_foot": 4}


def test_a_ball_foot_is_a_point_foot(tmp_path):
    robot = _biped("ball", folder=str(tmp_path))
    assert robot.soles == {}
    for foot in robot.feet:
        assert foot.sole is None and foot.own_spheres
        np.testing.assert_allclose(foot.point, [0, 0, -FOOT_DROP - FOOT[2] / 2], atol=1e-12)
    assert abs(_lowest_contact(robot, robot.standing_configuration())[0]) < 1e-12
    assert _floor_geoms(robot) == {"l_foot": 1, "r_foot": 1}  # the URDF's ball
    sc.PointContact("l_foot").bind(robot)
    with pytest.raises(CrossWBCError, match="or make it a point contact"):
        sc.SurfaceContact("l_foot").bind(robot)


def test_declared_soles_and_named_feet(tmp_path):
    path = _biped("spheres", folder=str(tmp_path)).urdf_path
    soles = [
        sc.Sole(f, (-0.05, 0.05), (-0.03, 0.03), -FOOT_DROP - FOOT[2] / 2)
        for f in ("l_foot", "r_foot")
    ]
    robot = sc.load_robot(urdf=path, soles=soles, standing=STAND)
    assert tuple(robot.soles.values()) == tuple(soles)
    assert all(f.own_spheres for f in robot.feet)  # the studs hold up the smaller sole
    larger = [sc.Sole(s.frame, (-0.2, 0.2), s.y, s.z) for s in soles]
    robot = sc.load_robot(urdf=path, soles=larger, standing=STAND)
    assert not any(f.own_spheres for f in robot.feet)  # corner spheres at the larger sole
    assert _floor_geoms(robot) == {"l_foot": 4, "r_foot": 4}


def test_a_surface_contact_with_a_sole_off_the_feet_is_refused(tmp_path):
    robot = _biped("box", folder=str(tmp_path))
    smaller = sc.Sole("l_foot", (-0.05, 0.05), (-0.03, 0.03), -0.055)
    sc.SurfaceContact("l_foot", sole=smaller).bind(robot)  # on a foot: fine
    hand = sc.Sole("l_forearm", (-0.02, 0.02), (-0.02, 0.02), -0.22)
    for contact in (sc.SurfaceContact("l_forearm", sole=hand), sc.PointContact("l_forearm")):
        with pytest.raises(CrossWBCError, match="on no foot of biped_box") as err:
            contact.bind(robot)
        assert "load_robot(..., feet=[...])" in str(err.value)


def test_feet_are_detected_only_where_there_is_collision_geometry(tmp_path):
    text = biped_urdf("box")
    bare = tmp_path / "bare.urdf"
    bare.write_text(
        text.replace(
            f'<collision><origin xyz="0 0 {-FOOT_DROP}"/><geometry><box size="{FOOT[0]} {FOOT[1]} '
            f'{FOOT[2]}"/></geometry></collision>',
            "",
        )
    )
    robot = sc.load_robot(urdf=bare)
    # The shanks are the lowest links with geometry now: the legs' feet, tilted when the knees
    # bend.
    assert [f.body for f in robot.feet] == ["l_shank", "r_shank"]
    with pytest.raises(CrossWBCError, match=r"the sole of 'l_shank' is tilted 17\.2 deg"):
        sc.load_robot(urdf=bare, standing=STAND)
    with pytest.raises(CrossWBCError, match="has no collision geometry"):
        sc.load_robot(urdf=bare, feet=["l_foot", "r_foot"])
    nothing = tmp_path / "nothing.urdf"
    nothing.write_text(text.replace("<collision>", "<!--").replace("</collision>", "-->"))
    robot = sc.load_robot(urdf=nothing)
    assert robot.feet == ()
    with pytest.raises(CrossWBCError, match="has no feet"):
        robot.standing_configuration()


# -- robots with COLLADA meshes -----------------------------------------------------------------
@pytest.mark.parametrize("path", [ICUB, pytest.param(ROMEO, marks=pytest.mark.slow)])
def test_collada_robots_get_soles_and_a_mujoco_twin(path):
    robot = sc.load_robot(urdf=robots_dir() / path)
    assert [f.frame for f in robot.feet] == ["l_sole", "r_sole"]
    for sole in robot.soles.values():
        # A foot's sole, longer forward (x) than across: COLLADA's Y-up meshes (iCub's) are
        # turned upright, or the foot would lie on its side.
        assert np.ptp(sole.x) > 1.5 * np.ptp(sole.y) > 0.07
        assert abs(sole.z) < 0.002  # the URDF's sole frame is on the sole
    m = robot.mj_model  # the meshes reached MuJoCo as STL copies
    assert m.nmesh > 10
    assert sum(_floor_geoms(robot).values()) == 8
    _twin_agrees(robot)  # with the inertias MuJoCo refused made valid in both models
    assert robot.adjusted_inertias


COLLADA = """<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="centimeter" meter="0.01"/><up_axis>UP</up_axis></asset>
  <library_geometries><geometry id="g"><mesh>
    <source id="p"><float_array id="a" count="9">1 2 3 4 5 6 7 8 10</float_array>
      <technique_common><accessor source="#a" count="3" stride="3"><param name="X" type="float"/>
      <param name="Y" type="float"/><param name="Z" type="float"/></accessor></technique_common>
    </source>
    <vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
    <triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/><p>0 1 2</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node id="n"><instance_geometry url="#g"/></node>
  </visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
"""


@pytest.mark.parametrize(
    ("up", "first"),
    [("Z_UP", (0.01, 0.02, 0.03)), ("Y_UP", (0.01, -0.03, 0.02)), ("X_UP", (-0.02, -0.03, 0.01))],
)
def test_collada_units_and_up_axis_are_applied(tmp_path, up, first):
    path = tmp_path / f"{up}.dae"
    path.write_text(COLLADA.replace("UP</up_axis>", f"{up}</up_axis>"))
    vertices, triangles = read_mesh(str(path))
    np.testing.assert_allclose(vertices[0], first, atol=1e-12)  # metres, z up
    assert triangles.tolist() == [[0, 1, 2]]


# -- the sole rectangle -------------------------------------------------------------------------
def test_the_sole_is_the_largest_rectangle_inside_the_contact_points():
    rng = np.random.default_rng(5)
    grid = np.linspace(0.0, 1.0, 15)
    lo, hi = np.triu_indices(len(grid), 1)  # every (min, max) pair of grid values
    for _ in range(20):
        xy = rng.normal(size=(int(rng.integers(4, 30)), 2)) * [0.2, 0.1]
        (x0, x1), (y0, y1) = inscribed_rectangle(xy)
        hull = ConvexHull(xy)
        A, b = hull.equations[:, :2], hull.equations[:, 2]
        corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
        assert np.all(A @ corners.T + b[:, None] <= 1e-12)
        # No rectangle of a 15 x 15 grid search inside the hull is larger.
        xs = xy[:, 0].min() + np.ptp(xy[:, 0]) * grid
        ys = xy[:, 1].min() + np.ptp(xy[:, 1]) * grid
        xa, xb = np.repeat(xs[lo], len(lo)), np.repeat(xs[hi], len(lo))
        ya, yb = np.tile(ys[lo], len(lo)), np.tile(ys[hi], len(lo))
        inside = np.ones(len(xa), bool)
        for px, py in ((xa, ya), (xb, ya), (xb, yb), (xa, yb)):
            inside &= np.all(A[:, :1] * px + A[:, 1:] * py + b[:, None] <= 0, axis=0)
        best = ((xb - xa) * (yb - ya))[inside].max()
        assert (x1 - x0) * (y1 - y0) >= best * (1 - 1e-9)
    assert inscribed_rectangle(np.array([[0.0, 0.0], [0.1, 0.001]])) is None  # an edge


# -- scenario files -----------------------------------------------------------------------------
STAND_TABLE = "{ " + ", ".join(f"{k} = {v}" for k, v in STAND.items()) + " }"
BIPED_FILE = f"""name = "biped_stand"
duration = 0.6
dt = 0.002

[robot]
urdf = "biped_box.urdf"
standing = {STAND_TABLE}

[[contacts]]
frame = "l_foot"

[[contacts]]
frame = "r_foot"

[[tasks]]
name = "balance"
kind = "com"
axes = "xyz"
priority = 1
kp = 100.0

[[tasks]]
name = "momentum"
kind = "angular_momentum"
priority = 1
kp = 10.0

[[tasks]]
name = "posture"
kind = "posture"
priority = 2
kp = 100.0
"""


def _biped_file(folder: Path, text: str = BIPED_FILE, feet: str = "box") -> Path:
    write_biped(folder, feet)
    path = folder / "stand.toml"
    path.write_text(text)
    return path


def test_a_file_declares_the_robot_its_soles_and_its_standing_pose(tmp_path):
    scenario = load_scenario(_biped_file(tmp_path))
    robot = scenario.load_robot()
    assert robot.name == "biped_box" and list(robot.soles) == ["l_foot", "r_foot"]
    q = scenario.initial_state(robot).q
    assert abs(_lowest_contact(robot, q)[0]) < 1e-12  # standing on the floor
    np.testing.assert_array_equal(q[7:], robot.pose("stand"))
    # Declared soles, an SRDF's states, armature and poses.
    (tmp_path / "biped.srdf").write_text(
        '<robot name="biped"><group_state name="bent" group="all">'
        + "".join(f'<joint name="{j}" value="{v}"/>' for j, v in STAND.items())
        + "</group_state></robot>"
    )
    table = (
        '[robot]\nurdf = "biped_box.urdf"\nsrdf = "biped.srdf"\nstanding = "bent"\n'
        'soles = [{ frame = "l_foot", x = [-0.08, 0.08], y = [-0.04, 0.04], z = -0.055 },'
        ' { frame = "r_foot", x = [-0.08, 0.08], y = [-0.04, 0.04], z = -0.055 }]\n'
        "armature = { l_knee = 0.01, r_knee = 0.01 }\nposes = { crouch = { l_knee = 1.2 } }\n"
    )
    text = BIPED_FILE.replace(
        f'[robot]\nurdf = "biped_box.urdf"\nstanding = {STAND_TABLE}\n', table
    )
    scenario = load_scenario(_biped_file(tmp_path, text))
    robot = scenario.load_robot()
    assert robot.soles["l_foot"].x == (-0.08, 0.08)
    np.testing.assert_array_equal(robot.pose("stand"), robot.pose("bent"))
    assert robot.armature == {"l_knee": 0.01, "r_knee": 0.01}
    assert robot.pose("crouch")[robot.joint_index("l_knee")] == 1.2
    assert robot.pose("crouch")[robot.joint_index("r_knee")] == STAND["r_knee"]


def test_a_declared_robot_table_is_written_back_to_the_same_robot(tmp_path):
    """``Scenario.to_toml`` writes the ``[robot]`` keys the parser read (declared soles,
    an SRDF state, armature, poses), so the file it writes loads the same robot."""
    (tmp_path / "biped.srdf").write_text(
        '<robot name="biped"><group_state name="bent" group="all">'
        + "".join(f'<joint name="{j}" value="{v}"/>' for j, v in STAND.items())
        + "</group_state></robot>"
    )
    table = (
        '[robot]\nurdf = "biped_box.urdf"\nsrdf = "biped.srdf"\nstanding = "bent"\n'
        'soles = [{ frame = "l_foot", x = [-0.08, 0.08], y = [-0.04, 0.04], z = -0.055 },'
        ' { frame = "r_foot", x = [-0.07, 0.09], y = [-0.04, 0.03], z = -0.055 }]\n'
        "armature = { l_knee = 0.01 }\nposes = { crouch = { l_knee = 1.2 } }\n"
    )
    text = BIPED_FILE.replace(
        f'[robot]\nurdf = "biped_box.urdf"\nstanding = {STAND_TABLE}\n', table
    )
    first = load_scenario(_biped_file(tmp_path, text))
    copy = tmp_path / "copy" / "written.toml"
    copy.parent.mkdir()
    copy.write_text(first.to_toml())
    again = load_scenario(copy)
    assert again.robot_spec == first.robot_spec
    a, b = first.load_robot(), again.load_robot()
    assert a.soles == b.soles and a.armature == b.armature
    np.testing.assert_array_equal(a.pose("crouch"), b.pose("crouch"))
    np.testing.assert_array_equal(first.initial_state(a).q, again.initial_state(b).q)


ROBOT_LINE = f"standing = {STAND_TABLE}\n"
BAD_ROBOT_TABLES = [  # (replacement of the standing line, key, words of the message)
    ('feet = ["l_fot", "r_foot"]\n', "robot.feet", "closest valid frames: l_foot, r_foot"),
    ('feet = ["l_ankle", "r_ankle"]\n', "robot.feet", "has no collision geometry"),
    ('feet = ["l_foot"]\nsoles = []\n', "robot.soles", "not both"),
    ("soles = []\n", "robot.soles", "a non-empty list"),
    (
        'soles = [{ frame = "l_foot", x = [0.1, -0.1], y = [-0.05, 0.05] }]\n',
        "robot.soles[0].x",
        "min < max",
    ),
    (
        'soles = [{ frame = "l_foot", x = [-0.1, 0.1], y = [-0.05] }]\n',
        "robot.soles[0].y",
        "2 finite numbers",
    ),
    (
        'soles = [{ frame = "l_fot", x = [-0.1, 0.1], y = [-0.05, 0.05] }]\n',
        "robot.soles[0].frame",
        "closest valid frames: l_foot",
    ),
    (
        'soles = [{ frame = "l_foot", x = [-0.1, 0.1], y = [-0.05, 0.05], zz = 0 }]\n',
        "robot.soles[0].zz",
        "one of the keys",
    ),
    ("standing = { l_knee = 9.0 }\n", "robot.standing.l_knee", "within its URDF limits"),
    ("standing = { l_kne = 0.5 }\n", "robot.standing", "closest valid joints: l_knee"),
    ('standing = "bent"\n', "robot.standing", "got 'bent'; valid poses: zero"),
    ("standing = { l_knee = 0.6 }\n", "robot.standing", "the sole of 'l_foot' is tilted"),
    ('srdf = "nope.srdf"\n', "robot.srdf", "an existing SRDF file"),
    ('base_link = "l_foot"\n', "robot.base_link", "root link 'pelvis'"),
    ('base_link = "pelvsi"\n', "robot.base_link", "closest valid frames: pelvis"),
    ("armature = { l_knee = -1.0 }\n", "robot.armature.l_knee", ">= 0"),
    ("armature = { knee = 0.1 }\n", "robot.armature", "valid joints: r_knee, l_knee"),
    ("poses = { crouch = { l_knee = true } }\n", "robot.poses.crouch.l_knee", "an angle in rad"),
    ("footing = 1\n", "robot.footing", "one of the keys"),
]


@pytest.mark.parametrize(("line", "key", "words"), BAD_ROBOT_TABLES)
def test_a_bad_robot_table_gets_a_whole_one_line_error_naming_its_key(tmp_path, line, key, words):
    path = _biped_file(tmp_path, BIPED_FILE.replace(ROBOT_LINE, line))
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    message = str(err.value)
    assert err.value.key == key, message
    assert words in message and "\n" not in message and "...>" not in message


@pytest.mark.parametrize(
    ("frame", "words"),
    [
        ("l_forearm", "is on no foot of biped_box (its feet: l_foot, r_foot)"),
        ("l_ankle", "is on no foot"),
    ],
)
def test_a_contact_off_the_feet_is_refused_by_the_file(tmp_path, frame, words):
    path = _biped_file(tmp_path, BIPED_FILE.replace('frame = "l_foot"', f'frame = "{frame}"'))
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert err.value.key == "contacts[0].frame"
    assert words in str(err.value) and "...>" not in str(err.value)


def test_a_surface_contact_without_a_sole_names_the_soles_whole(tmp_path):
    # The truncated message: every frame with a sole is listed, and the way out.
    write_biped(tmp_path, "box", sole_frames=True)
    text = BIPED_FILE.replace("biped_box.urdf", "biped_box_soles.urdf")
    with pytest.raises(ScenarioError) as err:
        load_scenario(_biped_file(tmp_path, text))
    assert err.value.key == "contacts[0].frame"
    assert str(err.value).endswith(
        "frames with soles on biped_box_soles: l_sole, r_sole (or pass sole=Sole(...), or make it "
        "a point contact)"
    )


def test_python_arguments_get_one_line_errors(tmp_path):
    path = _biped("box", folder=str(tmp_path)).urdf_path
    soles = [sc.Sole("l_foot", (-0.1, 0.1), (-0.05, 0.05), -0.055)]
    with pytest.raises(InvalidInput, match="not both"):
        sc.load_robot(urdf=path, feet=["l_foot"], soles=soles)
    with pytest.raises(InvalidInput, match=r"scenarios\.Sole"):
        sc.load_robot(urdf=path, soles=[("l_foot", (-0.1, 0.1), (-0.05, 0.05), 0.0)])
    with pytest.raises(InvalidInput, match="min < max"):
        sc.Sole("l_foot", (0.1, -0.1), (-0.05, 0.05), 0.0)
    with pytest.raises(UnknownFrame, match="l_foot"):
        sc.load_robot(urdf=path, feet=["l_fot"])
    text = biped_urdf("box")
    continuous = tmp_path / "continuous.urdf"
    continuous.write_text(
        text.replace(
            '<joint name="waist" type="revolute">', '<joint name="waist" type="continuous">'
        )
    )
    with pytest.raises(CrossWBCError, match="joint 'waist' is not revolute or prismatic"):
        sc.load_robot(urdf=continuous)
    massless = tmp_path / "massless.urdf"
    massless.write_text(re.sub(r'(<link name="l_forearm">)<inertial>.*?</inertial>', r"\1", text))
    with pytest.raises(CrossWBCError, match="joint 'l_elbow' moves no mass"):
        sc.load_robot(urdf=massless)


# -- closed loop: the robots stand --------------------------------------------------------------
def _stand(path: Path, duration: float) -> dict[str, dict[str, float]]:
    """Each controller drives its own run of the file: the largest base tilt (deg), the base's
    height change (m), and the feet's normal force over the weight at the end."""
    scenario = parse_scenario(tomllib.loads(path.read_text()), file=str(path))
    scenario = scenario.with_duration(duration)
    out = {}
    for driver in ("analytic", "hqp"):
        run = simulate(scenario, driver=driver, evaluate=[driver], mode="closed")
        assert run.end == "completed", run.end_message
        q = np.array(run.q)
        tilt = np.degrees(
            max(np.arccos(np.clip(pin.Quaternion(x[3:7]).matrix()[2, 2], -1, 1)) for x in q)
        )
        fz = sum(np.array(w)[-50:, 2].mean() for w in run.wrench_measured.values())
        out[driver] = {
            "tilt": tilt,
            "dz": abs(q[-1, 2] - q[0, 2]),
            "force": fz / (run.robot.mass * 9.81),
        }
    return out


def _assert_stands(measured: dict[str, dict[str, float]]) -> None:
    for driver, m in measured.items():
        assert m["tilt"] < 0.5, (driver, m)  # degrees
        assert m["dz"] < 1e-3, (driver, m)  # m
        assert abs(m["force"] - 1.0) < 1e-3, (driver, m)  # the feet carry the weight


def test_the_biped_stands_with_both_controllers(tmp_path):
    _assert_stands(_stand(_biped_file(tmp_path), 0.6))


@pytest.mark.slow
def test_crosswbc_compare_runs_a_urdf_robot_file(tmp_path, capsys):
    path = _biped_file(tmp_path)
    code = cli_main(
        [
            "compare",
            str(path),
            "--duration",
            "0.1",
            "--no-render",
            "--out",
            str(tmp_path / "report"),
        ]
    )
    assert code == 0, capsys.readouterr().err


ROBOT_TABLES = {
    "talos_corrected": (
        'urdf = "{r}/talos_data/robots/talos_reduced_corrected.urdf"\n'
        'srdf = "{r}/talos_data/srdf/talos.srdf"\nstanding = "half_sitting"',
        ["left_sole_link", "right_sole_link"],
    ),
    "romeo_small": (
        'urdf = "{r}/romeo_description/urdf/romeo_small.urdf"\n'
        'srdf = "{r}/romeo_description/srdf/romeo_small.srdf"\nstanding = "half_sitting"',
        ["l_sole", "r_sole"],
    ),
    "icub_reduced": (
        'urdf = "{r}/icub_description/robots/icub_reduced.urdf"',
        ["l_sole", "r_sole"],
    ),
}


@pytest.mark.slow
def test_a_quadruped_with_ball_feet_stands_on_point_contacts(tmp_path):
    # Solo-12 (example-robot-data): its feet are mesh balls, so point feet; four point contacts.
    robot = sc.load_robot(urdf=robots_dir() / "solo_description/robots/solo12.urdf")
    assert all(f.sole is None for f in robot.feet) and len(robot.feet) == 4
    text = BIPED_FILE.replace(
        f'urdf = "biped_box.urdf"\nstanding = {STAND_TABLE}', f'urdf = "{robot.urdf_path}"'
    )
    contacts = "".join(f'[[contacts]]\nframe = "{f.frame}"\nkind = "point"\n\n' for f in robot.feet)
    text = re.sub(r'(\[\[contacts\]\]\nframe = "[lr]_foot"\n\n)+', contacts, text)
    path = tmp_path / "solo.toml"
    path.write_text(text)
    measured = _stand(path, 2.0)
    for driver, m in measured.items():
        assert m["tilt"] < 1.0 and m["dz"] < 3e-3, (driver, m)
        assert abs(m["force"] - 1.0) < 5e-3, (driver, m)


@pytest.mark.slow
@pytest.mark.parametrize("name", [*ROBOT_TABLES, *(f"biped_{k}" for k in FEET)])
def test_urdf_robots_stand_for_two_seconds(tmp_path, name):
    if name.startswith("biped_"):
        path = _biped_file(tmp_path, BIPED_FILE.replace("biped_box", name), feet=name[6:])
    else:
        table, feet = ROBOT_TABLES[name]
        text = BIPED_FILE.replace(
            f'urdf = "biped_box.urdf"\nstanding = {STAND_TABLE}', table.format(r=robots_dir())
        )
        for old, new in zip(["l_foot", "r_foot"], feet, strict=True):
            text = text.replace(f'frame = "{old}"', f'frame = "{new}"')
        path = tmp_path / "stand.toml"
        path.write_text(text)
    _assert_stands(_stand(path, 2.0))

"""The wall compass: odometry's heading drift corrected by the walls beside the robot."""

from __future__ import annotations

import numpy as np

from behaviors.wall_compass import WallCompass
from body.arcos.params import params_for
from sim.motion import SimBody
from sim.world import load_world

RING = params_for("Pioneer", "p2dx").front_ring  # what the fake Pioneer hears: the front ring


def _ranges(body: SimBody, pose) -> dict[int, float]:
    body.place_at(pose)
    return dict(enumerate(body.sonar_ranges_mm(RING)))


def test_the_sonars_beside_a_wall_tell_the_robot_its_angle_to_it():
    body = SimBody(load_world("office"), start=(3000.0, 5750.0, 0.0), seed=3)
    compass = WallCompass(RING)
    for true_deg in (-20.0, -7.0, 0.0, 4.0, 12.0):
        ranges = _ranges(body, (3000.0, 5750.0, true_deg))
        angles = [compass.wall_angle(ranges, sign, sonars) for sign, sonars in compass._sides]  # left, right wall
        heard = [a for a in angles if a is not None]
        assert heard and all(abs(a - true_deg) < 1.5 for a in heard)


def test_a_drifted_heading_is_pulled_back_to_the_walls_and_an_open_view_leaves_it():
    """Odometry says 0 deg where the robot stands at 9 deg in a corridor: the
    corrected heading goes to 9 deg within a dozen standstills (each moves it a
    third of the way). In the open middle of the hall nothing is heard and nothing
    changes."""
    body = SimBody(load_world("office"), start=(3000.0, 5750.0, 9.0), seed=4)
    compass = WallCompass(RING)
    for _ in range(12):
        pose = compass.update((0.0, 0.0, 0.0), _ranges(body, (3000.0, 5750.0, 9.0)))
    assert abs(pose[2] - 9.0) < 1.5 and compass.corrections == 12
    hall = WallCompass(RING)
    assert hall.update((0.0, 0.0, 0.0), _ranges(body, (14500.0, 4500.0, 9.0))) == (0.0, 0.0, 0.0)
    assert hall.corrections == 0


def test_the_position_is_dead_reckoned_along_the_corrected_heading():
    compass = WallCompass(RING)
    compass.update((0.0, 0.0, 0.0), {})
    compass.pose = (0.0, 0.0, 90.0)  # as if the walls had said the robot faces 90 deg
    x, y, theta = compass.update((500.0, 0.0, 0.0), {})  # odometry: 500 mm ahead
    assert np.allclose((x, y, theta), (0.0, 500.0, 90.0), atol=1e-9)
    x, y, theta = compass.update((500.0, 0.0, 90.0), {})  # a quarter turn left
    assert np.allclose((x, y, theta), (0.0, 500.0, 180.0), atol=1e-9) or np.allclose(
        (x, y, theta), (0.0, 500.0, -180.0), atol=1e-9)


def test_the_explorer_plans_on_a_heading_the_walls_keep_true(monkeypatch):
    """1000 actions of the frontier explorer on the office floor (the kinematic
    double: the simulator's slip, 3% a turn): the heading it plans on stays
    nearer the truth than odometry's, which wanders off by tens of degrees (the
    walls correct it in the rooms and corridors, rarely in the open hall where
    it starts)."""
    import tests.kinematic_robot as kinematic

    corrected, pairs = [], []  # (odometry's, the corrected heading) at each choice; (those, the true heading)
    paired = [0]  # choices seen by the last motion
    update, start_action = WallCompass.update, kinematic.KinematicRobot.start_action

    def recording_update(self, odom, sonar):
        pose = update(self, odom, sonar)
        corrected.append((odom[2], pose[2]))
        return pose

    def recording_start(self, distance_mm, rotation_deg, timeout_s):
        if len(corrected) > paired[0]:  # the first motion since the last choice: the robot stood there
            pairs.append((*corrected[-1], self.body.true_pose[2]))
            paired[0] = len(corrected)
        start_action(self, distance_mm, rotation_deg, timeout_s)

    monkeypatch.setattr(WallCompass, "update", recording_update)
    monkeypatch.setattr(kinematic.KinematicRobot, "start_action", recording_start)
    explore, _brain, _truth = kinematic.train_kinematic("office", start="hall-entrance-west", steps=1000, seed=1,
                                                        strategy="frontier")
    odom, planned, true = np.array(pairs).T
    true = true - true[0]
    odom_error = np.abs((odom - true + 180.0) % 360.0 - 180.0)
    planned_error = np.abs((planned - true + 180.0) % 360.0 - 180.0)
    assert explore.compass.corrections > 50
    assert np.median(planned_error) < 0.5 * np.median(odom_error)
    assert np.mean(planned_error < 10.0) > 0.8 and np.mean(odom_error < 10.0) < 0.2  # 97% and 14% (44% and 5% with bare quarter turns)


def test_the_explorers_turns_keep_the_robot_facing_along_the_buildings_axes(monkeypatch):
    """The same 1000 actions: each quarter turn is squared to the axis the corrected heading says is nearest,
    so the true heading stays near the building's axes (without it, 20% of the office's 21,235 training
    pictures faced within 10 deg of one: as if at random) and two visits of a spot face the same ways."""
    import tests.kinematic_robot as kinematic

    true_headings, turns = [], []
    start_action = kinematic.KinematicRobot.start_action

    def recording_start(self, distance_mm, rotation_deg, timeout_s):
        true_headings.append(self.body.true_pose[2])
        turns.append(rotation_deg)
        start_action(self, distance_mm, rotation_deg, timeout_s)

    monkeypatch.setattr(kinematic.KinematicRobot, "start_action", recording_start)
    kinematic.train_kinematic("office", start="hall-entrance-west", steps=1000, seed=1, strategy="frontier")
    off_axis = np.abs((np.array(true_headings) + 45.0) % 90.0 - 45.0)
    turns = np.abs(np.array(turns))
    squared = turns[(turns > 45.0) & (turns < 135.0)]
    assert np.mean(off_axis < 10.0) > 0.9
    assert np.mean(np.abs(squared - 90.0) > 0.5) > 0.3  # 47% of the turns are not the bare 90 deg

"""Success: AABB centre inside the target AABB, for the dwell time, nearly stationary (docs/design/sim.md)."""

import numpy as np
import pytest

from morphformer.sim import make_env
from morphformer.sim.success import SuccessCriterion, SuccessTracker, distance_to_box

DT = 0.1


def _feed(tracker: SuccessTracker, states: list[tuple[bool, float]]) -> bool:
    return [tracker.update(inside, speed, (i + 1) * DT) for i, (inside, speed) in enumerate(states)][-1]


def test_inside_but_moving_is_not_a_success():
    assert not _feed(SuccessTracker(), [(True, 0.2)] * 20)


def test_inside_for_less_than_the_dwell_time_is_not_a_success():
    assert not _feed(SuccessTracker(), ([(True, 0.0)] * 4 + [(False, 0.0)]) * 4)


def test_held_still_for_the_dwell_time_is_a_success_with_its_time():
    tracker = SuccessTracker(SuccessCriterion(dwell=0.5, max_speed=0.05))
    assert _feed(tracker, [(False, 0.0)] * 3 + [(True, 0.01)] * 6)
    assert tracker.time_to_success == pytest.approx(0.9)


@pytest.fixture
def env(toy_arm):
    env = make_env(toy_arm, "cube_in_bowl", obs_mode="state")
    env.reset(seed=1)
    return env


def _resting_in_target(env) -> np.ndarray:
    lo, hi = env.target_region()
    centre = (lo + hi) / 2
    centre[2] = lo[2] + env.task.obj.half_height(env.layout.obj.scale) + 1e-3
    return centre


def test_object_placed_in_target_and_still_succeeds_after_the_dwell(env):
    env.set_object_state(_resting_in_target(env))
    hold = env.home_position()
    times = []
    for _ in range(10):
        _, reward, terminated, _, info = env.step(hold)
        times.append(info["time"])
        if terminated:
            break
    assert info["success"] and info["is_success"] and reward == 1.0
    assert 0.5 <= info["time_to_success"] <= 0.75


def test_object_placed_in_target_but_moving_is_not_a_success(env):
    pos = _resting_in_target(env)
    for step in range(15):  # pushed to and fro inside the target at 0.3 m/s
        offset = np.array([0.015 if step % 2 else -0.015, 0.0, 0.0])
        env.set_object_state(pos + offset, velocity=-offset / 0.05)
        _, _, terminated, _, info = env.step(env.home_position())
    assert not terminated and not info["success"] and info["time_to_success"] is None


def test_object_in_target_shorter_than_the_dwell_is_not_a_success(env):
    outside = np.array([*env.layout.obj.xy, env.task.obj.half_height(env.layout.obj.scale)])
    for _ in range(3):
        env.set_object_state(_resting_in_target(env))
        for _ in range(3):  # 0.3 s < 0.5 s dwell
            _, _, terminated, _, info = env.step(env.home_position())
            assert not terminated
        env.set_object_state(outside)
        env.step(env.home_position())
    assert not info["success"]


def test_distance_to_box_is_zero_inside_and_euclidean_outside():
    lo, hi = np.zeros(3), np.ones(3)
    assert distance_to_box(np.array([0.5, 0.5, 0.5]), lo, hi) == 0.0
    assert distance_to_box(np.array([2.0, 0.5, 0.5]), lo, hi) == pytest.approx(1.0)
    assert distance_to_box(np.array([-3.0, 5.0, 0.5]), lo, hi) == pytest.approx(5.0)  # (3, 4, 0)


def test_progress_reports_the_highest_lift_and_the_closest_approach_so_far(env):
    start = env.object_centre()
    _, _, _, _, info = env.step(env.home_position())
    assert (
        abs(info["max_lift"]) < 0.01 and info["min_target_distance"] > 0.02
    )  # resting at its start, away from the target
    start_distance = info["start_target_distance"]
    env.set_object_state(start + np.array([0.0, 0.0, 0.10]))  # held up 10 cm (it falls back afterwards)
    env.step(env.home_position())
    env.set_object_state(_resting_in_target(env))
    _, _, _, _, info = env.step(env.home_position())
    assert info["max_lift"] > 0.05 and info["min_target_distance"] == 0.0
    env.set_object_state(start)
    _, _, _, _, info = env.step(env.home_position())
    assert info["max_lift"] > 0.05 and info["min_target_distance"] == 0.0  # the best so far, not the latest
    assert info["start_target_distance"] == start_distance
    env.reset(seed=1)
    _, _, _, _, info = env.step(env.home_position())
    assert abs(info["max_lift"]) < 0.01 and info["min_target_distance"] > 0.02  # reset starts over

"""Action representations end to end: env -> dataset -> normalised batch -> (a perfect model's) output
-> env command, for `absolute`, `velocity` and `delta`; a demonstration replayed that way succeeds."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from morphformer.data.actions import COMMAND_MODE, ActionSpace
from morphformer.data.dataset import DatasetSpec, EmbodimentDataset
from morphformer.data.tokenizer import WordTokenizer
from morphformer.data.transforms import PolicyTransform
from morphformer.embodiment import load_embodiment
from morphformer.sim import collect, make_env
from morphformer.train.trainer import compute_norm_stats

SEED = 1_000_000
HORIZON = 8


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> dict[str, object]:
    """One clean (no DART noise) Panda demonstration per command mode, state track."""
    roots = {}
    for mode in ("absolute", "velocity"):
        root = tmp_path_factory.mktemp("actions") / mode
        parser = argparse.ArgumentParser()
        collect.add_arguments(parser)
        args = parser.parse_args(
            [
                "--embodiment",
                "panda",
                "--task",
                "cube_in_bowl",
                "--episodes",
                "1",
                "--out",
                str(root),
                "--obs-mode",
                "state",
                "--action-mode",
                mode,
                "--action-noise",
                "0",
                "--seed",
                str(SEED),
            ]
        )
        assert collect.run(args) == 0
        roots[mode] = root
    return roots


@pytest.mark.parametrize("kind", ["absolute", "velocity", "delta"])
def test_a_demo_round_trips_through_the_normalised_batch_and_replays_to_success(demos, kind):
    panda = load_embodiment("panda")
    spec = DatasetSpec(
        "local/panda",
        "panda",
        root=str(demos[COMMAND_MODE[kind]]),
        action_space=kind,
        env_state_key="observation.environment_state",
    )
    dataset = EmbodimentDataset(spec, panda, horizon=HORIZON)
    stats = compute_norm_stats([dataset], 100_000, 0)
    transform = PolicyTransform(
        WordTokenizer.from_tasks(dataset.tasks),
        stats,
        16,
        (),
        64,
        env_state_dim=14,
        action_spaces={"panda": dataset.action_space},
    )
    recorded = dataset.action_chunks(np.arange(len(dataset)))  # [N, H, J] the dataset's own column

    env = make_env("panda", "cube_in_bowl", obs_mode="state", action_mode=COMMAND_MODE[kind], render_mode=None)
    obs, _ = env.reset(seed=SEED)
    info = {"success": False}
    for start in range(0, len(dataset), HORIZON):
        # The replay is on the demo's path. Not bit-exact: velocities stored as float32 integrate to
        # targets that differ by ~1e-7, which the contacts amplify by CPU (9e-5 rad seen on an AMD EPYC);
        # a wrong conversion is off by far more than 1e-3 rad.
        np.testing.assert_allclose(obs["state"], dataset[start]["state"], atol=1e-3)
        item = transform({**dataset[start], "images": {}}, "panda")
        assert item["env_state"].shape == (14,) and item["actions"].shape == (HORIZON, 32)
        output = item["actions"][None, :, : panda.num_joints].numpy()  # what a perfect model predicts
        commands = transform.robot_actions(output, obs["state"][None], "panda")[0]
        np.testing.assert_allclose(commands, recorded[start], atol=1e-5)
        for command in commands[: min(HORIZON, len(dataset) - start)]:
            obs, _, terminated, truncated, info = env.step(command)
            if terminated or truncated:
                break
        if info["success"]:
            break
    assert info["success"]


def test_delta_keeps_the_gripper_absolute_and_inverts_exactly():
    space = ActionSpace.of("delta", load_embodiment("panda"))
    assert space.relative.tolist() == [True] * 7 + [False]
    rng = np.random.default_rng(0)
    actions, state = rng.normal(size=(2, 4, 8)), rng.normal(size=(2, 8))
    model = space.to_model(actions, state)
    np.testing.assert_allclose(model[..., 7], actions[..., 7])
    np.testing.assert_allclose(model[..., :7], actions[..., :7] - state[:, None, :7])
    np.testing.assert_allclose(space.to_robot(model, state), actions, rtol=1e-6)


def test_a_dataset_recorded_in_one_mode_is_not_read_as_another(demos):
    from morphformer.errors import DatasetMismatchError

    spec = DatasetSpec("local/panda", "panda", root=str(demos["absolute"]), action_space="velocity")
    with pytest.raises(DatasetMismatchError, match=r"recorded as 'absolute'.*--action-mode velocity"):
        EmbodimentDataset(spec, load_embodiment("panda"), horizon=HORIZON)

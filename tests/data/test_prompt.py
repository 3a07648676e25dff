import numpy as np
import pytest
import torch

from morphformer.data.normalize import EmbodimentStats, QuantileStats
from morphformer.data.tokenizer import WordTokenizer
from morphformer.data.transforms import PolicyTransform, build_prompt, collate, discretize_state, resize_with_pad
from morphformer.embodiment import EmbodimentBatch
from morphformer.errors import ConfigError, DatasetMismatchError


def test_prompt_is_the_pi05_format():
    prompt = build_prompt(" pick_up the\ncube ", np.array([-1.0, 0.0, 1.0]))
    assert prompt == "Task: pick up the cube, State: 0 128 255;\nAction: "


def test_state_bins_follow_openpi_digitize():
    state = np.array([-1.0, -0.999, -0.5, 0.0, 0.4999, 0.999, 1.0, 7.0, -7.0])
    edges = np.linspace(-1, 1, 257)[:-1]
    expected = np.digitize(np.clip(state, -1, 1), edges) - 1
    np.testing.assert_array_equal(discretize_state(state), expected)
    assert discretize_state(np.array([1.0]))[0] == 255 and discretize_state(np.array([-7.0]))[0] == 0


def test_word_tokenizer_knows_every_prompt_word():
    tokenizer = WordTokenizer.from_tasks(["put the cube in the bowl"])
    ids = tokenizer.encode(build_prompt("put the cube in the bowl", np.linspace(-1, 1, 8)))
    assert ids[0] == tokenizer.bos_id and tokenizer.unk_id not in ids
    assert tokenizer.encode("Task: fly away")[-1] == tokenizer.unk_id


def test_images_are_resized_with_padding_to_minus_one_one():
    wide = np.full((20, 40, 3), 255, np.uint8)
    out = resize_with_pad(wide, 32)
    assert out.shape == (3, 32, 32) and out.dtype == torch.float32
    assert out[:, 16].min() > 0.999  # image rows
    assert out[:, 0].max() == -1.0 and out[:, -1].max() == -1.0  # black padding rows top and bottom


def _transform(num_joints=6, max_token_len=48, env_dim=0, **options):
    env_stats = QuantileStats(-np.ones(env_dim), np.ones(env_dim)) if env_dim else None
    stats = {
        "arm": EmbodimentStats(
            QuantileStats(-np.ones(num_joints), np.ones(num_joints)),
            QuantileStats(-2 * np.ones(num_joints), 2 * np.ones(num_joints)),
            env_stats,
        )
    }
    return PolicyTransform(
        WordTokenizer.from_tasks(["stack"]),
        stats,
        image_size=16,
        image_slots=("scene", "wrist"),
        max_token_len=max_token_len,
        **options,
    )


def test_sample_is_padded_to_32_dims_with_a_mask(so101):
    sample = {
        "state": np.zeros(6),
        "actions": np.ones((4, 6)),
        "images": {"scene": np.zeros((8, 8, 3), np.uint8)},
        "task": "stack",
    }
    item = _transform()(sample, "arm")
    assert item["actions"].shape == (4, 32)
    assert torch.all(item["actions"][:, :6] == 0.5) and torch.all(item["actions"][:, 6:] == 0)
    assert item["action_dim_mask"].tolist() == [True] * 6 + [False] * 26
    assert item["image_masks"]["scene"] and not item["image_masks"]["wrist"]  # absent camera: masked
    assert item["tokens"].shape == (48,)
    batch = collate([item, item], EmbodimentBatch.from_embodiments([so101]))
    assert batch.emb.joint_mask.shape == (2, 6)


def test_environment_state_goes_into_the_prompt_as_bins_when_asked():
    prompt = build_prompt("stack", np.array([0.0]), env_state_norm=np.array([-1.0, 1.0]))
    assert prompt == "Task: stack, State: 128, Env: 0 255;\nAction: "
    in_prompt = _transform(num_joints=2, env_dim=3, env_state_in_prompt=True)
    sample = {"state": np.zeros(2), "environment_state": np.array([-1.0, 0.0, 1.0]), "task": "stack"}
    item = in_prompt(sample, "arm")
    assert "env_state" not in item and in_prompt.tokenizer.unk_id not in item["tokens"].tolist()
    without = _transform(num_joints=2, env_dim=3)(sample, "arm")
    assert item["token_mask"].sum() == without["token_mask"].sum() + 6  # ",", "env", ":" and 3 bins
    with pytest.raises(DatasetMismatchError, match="environment state"):
        in_prompt({"state": np.zeros(2), "task": "stack"}, "arm")


def test_a_localization_target_is_the_padded_env_state_where_a_sample_has_one_and_optional_at_inference():
    transform = _transform(num_joints=2, env_dim=3, localization_dim=5)
    sample = {"state": np.zeros(2), "environment_state": np.array([-1.0, 0.0, 1.0]), "task": "stack"}
    item = transform(sample, "arm")
    assert item["env_state"].tolist() == [-1.0, 0.0, 1.0, 0.0, 0.0]
    inference = transform({"state": np.zeros(2), "task": "stack"}, "arm")
    assert (
        "env_state" not in inference and inference["token_mask"].sum() == item["token_mask"].sum()
    )  # not in the prompt
    with pytest.raises(DatasetMismatchError, match="localization_dim=2"):
        _transform(num_joints=2, env_dim=3, localization_dim=2)(sample, "arm")


def test_collate_cuts_prompts_to_the_batch_longest(so101):
    transform = _transform()
    short, long = ({"state": np.zeros(6), "images": {}, "task": task} for task in ("stack", "stack stack stack"))
    items = [transform(short, "arm"), transform(long, "arm")]
    longest = int(items[1]["token_mask"].sum())
    batch = collate(items, EmbodimentBatch.from_embodiments([so101]))
    assert batch.obs.tokens.shape == (2, longest) and batch.obs.token_mask[1].all()
    assert batch.obs.token_mask[0].sum() == items[0]["token_mask"].sum()


def test_prompt_longer_than_max_token_len_is_a_config_error():
    sample = {"state": np.zeros(6), "images": {}, "task": "stack"}
    with pytest.raises(ConfigError, match="max_token_len"):
        _transform(max_token_len=8)(sample, "arm")


def test_state_of_wrong_size_is_a_mismatch():
    with pytest.raises(DatasetMismatchError, match="expected \\(6,\\)"):
        _transform()({"state": np.zeros(5), "images": {}, "task": "stack"}, "arm")


def test_prompt_equals_lerobots_pi05_processor():
    from lerobot.lerobot_types import TransitionKey
    from lerobot.policies.pi05.processor_pi05 import Pi05PrepareStateTokenizerProcessorStep
    from lerobot.utils.constants import OBS_STATE

    state = np.array([[-1.0, -0.3, 0.0, 0.5, 0.999, 1.0]], np.float32)
    task = " pick_up the\ncube "
    transition = {
        TransitionKey.OBSERVATION: {OBS_STATE: torch.from_numpy(state)},
        TransitionKey.COMPLEMENTARY_DATA: {"task": [task]},
    }
    expected = Pi05PrepareStateTokenizerProcessorStep()(transition)[TransitionKey.COMPLEMENTARY_DATA]["task"][0]
    assert build_prompt(task, state[0]) == expected


def test_camera_mapping_routes_dataset_cameras_to_image_slots():
    base = _transform()
    mapped = PolicyTransform(
        base.tokenizer, base.norm_stats, 16, ("scene", "wrist"), 48, cameras={"arm": {"front": "wrist"}}
    )
    image = np.full((8, 8, 3), 255, np.uint8)
    sample = {"state": np.zeros(6), "images": {"observation.images.front": image, "scene": image}, "task": "stack"}
    item = mapped(sample, "arm")
    assert item["image_masks"]["wrist"] and not item["image_masks"]["scene"]  # only mapped cameras are used
    assert item["images"]["wrist"].min() > 0.99 and item["images"]["scene"].max() == -1.0
    unmapped = base(sample, "arm")  # no mapping: cameras named like a slot fill it
    assert unmapped["image_masks"]["scene"] and not unmapped["image_masks"]["wrist"]

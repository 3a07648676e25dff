"""The paper's public datasets, their published schemas bound to our embodiments.

One row per dataset: where its feature keys, shapes and fps come from is in `source`; what
could not be confirmed from a published `meta/info.json` says so in `unconfirmed`.

| preset      | hub id                                                   | embodiment | dims | fps | cameras -> image slots                                   |
|-------------|----------------------------------------------------------|------------|------|-----|----------------------------------------------------------|
| droid       | lerobot/droid_1.0.1 (velocity: `action.joint_velocity` + `action.gripper_position`) | panda | 8 | 15 | exterior_1_left -> base_0_rgb, wrist_left -> left_wrist_0_rgb |
| g1_dex1     | unitreerobotics/G1_Dex1_PickPlaceRedBlock_Dataset_Sim    | g1_dex1    | 16   | 30  | cam_left_high -> base, cam_left_wrist -> left wrist, cam_right_wrist -> right wrist |
| so101_orange| LightwheelAI/leisaac-pick-orange                         | so101      | 6    | 30  | front -> base_0_rgb, wrist -> left_wrist_0_rgb            |

`paper_dataset("droid", episode_fraction=0.125)` is the paper's 1/8 DROID subset (a fixed seeded
draw of episodes, `DROID_SUBSET_SEED`); `DROID_SO101_MIXTURE` is the 8:2 Panda:SO101 mixture.
The task field of all three is LeRobot's standard `task` (via `task_index`).
"""

from __future__ import annotations

from dataclasses import dataclass

from morphformer.data.dataset import DatasetSpec
from morphformer.errors import ConfigError

PI05_SLOTS = ("base_0_rgb", "left_wrist_0_rgb", "right_wrist_0_rgb")  # openpi's image slots
DROID_SUBSET_FRACTION = 0.125  # the paper trains on 1/8 of DROID
DROID_SUBSET_SEED = 0

G1_JOINTS = tuple(
    f"k{side}{part}"
    for side in ("Left", "Right")
    for part in ("ShoulderPitch", "ShoulderRoll", "ShoulderYaw", "Elbow", "WristRoll", "WristPitch", "WristYaw")
) + ("kLeftGripper", "kRightGripper")


@dataclass(frozen=True)
class DatasetPreset:
    """A public dataset's published schema and its binding to one of our embodiments.

    state_names / action_names: the published per-dimension names, in order.
    cameras: dataset camera name (without `observation.images.`) -> our image slot.
    check_joint_names: False where the published names are not our embodiment's joint names
    (the dims are bound by order; `joint_order` says which of our joints each one is).
    """

    name: str
    repo_id: str
    embodiment: str
    fps: int
    state_names: tuple[str, ...]
    action_names: tuple[str, ...]
    cameras: dict[str, str]
    image_shape: tuple[int, int, int]  # (h, w, 3) as published
    codebase_version: str
    robot_type: str
    joint_order: str
    source: str
    unconfirmed: str = ""
    state_key: str = "observation.state"
    action_key: str | tuple[str, ...] = "action"
    action_space: str = "absolute"  # data/actions.py
    action_widths: tuple[int, ...] = ()  # dims of each `action_key` column when there are several
    check_joint_names: bool = True

    @property
    def action_splits(self) -> dict[str, int] | None:
        """{column: dims} of an action spread over several published columns (None: one column)."""
        return None if isinstance(self.action_key, str) else dict(zip(self.action_key, self.action_widths, strict=True))

    def spec(
        self,
        root: str | None = None,
        weight: float = 1.0,
        episode_fraction: float = 1.0,
        episode_seed: int = DROID_SUBSET_SEED,
    ) -> DatasetSpec:
        """The DatasetSpec that trains on this dataset (from `root` if it is downloaded there)."""
        return DatasetSpec(
            self.repo_id,
            self.embodiment,
            root=root,
            weight=weight,
            cameras=dict(self.cameras),
            state_key=self.state_key,
            action_key=self.action_key,
            action_space=self.action_space,
            check_joint_names=self.check_joint_names,
            episode_fraction=episode_fraction,
            episode_seed=episode_seed,
        )


DROID_JOINTS = tuple(f"joint_{i}" for i in range(7)) + ("gripper",)
SO101_JOINTS = (
    "shoulder_pan.pos",
    "shoulder_lift.pos",
    "elbow_flex.pos",
    "wrist_flex.pos",
    "wrist_roll.pos",
    "gripper.pos",
)

DATASET_PRESETS: dict[str, DatasetPreset] = {
    "droid": DatasetPreset(
        name="droid",
        repo_id="lerobot/droid_1.0.1",
        embodiment="panda",
        fps=15,
        state_names=DROID_JOINTS,
        action_names=DROID_JOINTS,
        cameras={"exterior_1_left": "base_0_rgb", "wrist_left": "left_wrist_0_rgb"},
        image_shape=(180, 320, 3),
        codebase_version="v3.0",
        robot_type="Franka",
        # openpi's pi05_droid acts in joint velocities + gripper position (its DROID runtime integrates them)
        action_key=("action.joint_velocity", "action.gripper_position"),
        action_widths=(7, 1),
        action_space="velocity",
        joint_order="joint_0..joint_6 = panda_joint1..panda_joint7, gripper = panda_finger_joint1 (gripper_position, 0 open .. 1 closed)",
        source="LeRobot's DROID port, examples/port_datasets/droid_rlds/port_droid.py (DROID_FEATURES, DROID_FPS=15, "
        "robot_type Franka), the script that writes lerobot/droid_1.0.1: observation.state = joint_position (7) + "
        "gripper_position (1); actions as separate features action.joint_velocity (7), action.joint_position (7), "
        "action.gripper_position (1) besides the concatenated absolute `action`; we read joint_velocity + "
        "gripper_position, the action space of openpi's pi05_droid (15 Hz); task = "
        "language_instruction; a third camera exterior_2_left is published and left unused, as openpi's DROID "
        "policy does",
        unconfirmed="read from the writer script, not from the hub's meta/info.json (not reachable here)",
        check_joint_names=False,
    ),
    "g1_dex1": DatasetPreset(
        name="g1_dex1",
        repo_id="unitreerobotics/G1_Dex1_PickPlaceRedBlock_Dataset_Sim",
        embodiment="g1_dex1",
        fps=30,
        state_names=G1_JOINTS,
        action_names=G1_JOINTS,
        cameras={
            "cam_left_high": "base_0_rgb",
            "cam_left_wrist": "left_wrist_0_rgb",
            "cam_right_wrist": "right_wrist_0_rgb",
        },
        image_shape=(480, 640, 3),
        codebase_version="v3.0",
        robot_type="Unitree_G1_Dex1_Sim",
        joint_order="kLeft*/kRight* arm joints = left_/right_{shoulder_pitch..wrist_yaw}_joint, then "
        "kLeftGripper, kRightGripper = left_/right_gripper_joint (our g1_dex1 order)",
        source="unitree_lerobot's converter config Unitree_G1_Dex1_Sim (utils/constants.py: 16 motors kLeftShoulderPitch.."
        "kRightGripper, cameras cam_left_high, cam_left_wrist, cam_right_wrist); users of the dataset report "
        "codebase v3.0, 216 episodes, 640x480 images, state/action [left arm 7, right arm 7, left gripper, right gripper]",
        unconfirmed="fps 30 is unitree_lerobot's recording default, not read from the dataset's meta/info.json",
        check_joint_names=False,
    ),
    "so101_orange": DatasetPreset(
        name="so101_orange",
        repo_id="LightwheelAI/leisaac-pick-orange",
        embodiment="so101",
        fps=30,
        state_names=SO101_JOINTS,
        action_names=SO101_JOINTS,
        cameras={"front": "base_0_rgb", "wrist": "left_wrist_0_rgb"},
        image_shape=(480, 640, 3),
        codebase_version="v2.1",
        robot_type="so101_follower",
        joint_order="the published names are our so101 joint names with a .pos suffix (checked by name)",
        source="the dataset's meta/info.json as quoted by its users: codebase v2.1, 60 episodes, 36,293 frames, 30 fps, "
        "observation.state/action float32[6] named shoulder_pan.pos..gripper.pos (motor degrees, gripper 0-100), "
        "observation.images.front and .wrist 480x640 AV1 video; task 'Grab orange and place into plate'",
        unconfirmed="the hub copy is LeRobot v2.1: convert it once with "
        "`python -m lerobot.datasets.v30.convert_dataset_v21_to_v30 --repo-id=LightwheelAI/leisaac-pick-orange` "
        "before training (LeRobot 0.6.1 reads v3.0 only)",
    ),
}

# The paper's multi-embodiment run: Panda (the DROID 1/8 subset) : SO101 = 8 : 2 per mini-batch draw.
DROID_SO101_WEIGHTS = {"droid": 8.0, "so101_orange": 2.0}


def paper_dataset(
    name: str, root: str | None = None, weight: float = 1.0, episode_fraction: float | None = None
) -> DatasetSpec:
    """A DatasetSpec of one paper dataset; DROID defaults to the paper's 1/8 episode subset."""
    if name not in DATASET_PRESETS:
        raise ConfigError(f"unknown dataset preset {name!r}; choose from {', '.join(DATASET_PRESETS)}")
    if episode_fraction is None:
        episode_fraction = DROID_SUBSET_FRACTION if name == "droid" else 1.0
    return DATASET_PRESETS[name].spec(root=root, weight=weight, episode_fraction=episode_fraction)


def droid_so101_mixture(
    droid_root: str | None = None, so101_root: str | None = None
) -> tuple[DatasetSpec, DatasetSpec]:
    """The 8:2 DROID(1/8) + LeIsaac pick-orange mixture of the paper's multi-embodiment run."""
    return (
        paper_dataset("droid", droid_root, DROID_SO101_WEIGHTS["droid"]),
        paper_dataset("so101_orange", so101_root, DROID_SO101_WEIGHTS["so101_orange"]),
    )

"""The pick-and-place gymnasium env, registered as `morphformer/PickPlace-v0`.

Observation: `{"state": [J] float32 joint positions, "environment_state": [14] float32 object and
target poses (ENV_STATE_NAMES), "images": {"scene", "wrist": [S, S, 3] uint8}, "task": str}`; with
`obs_mode="state"` no images but `"object_poses"` (`{"object", "target": [7] float32 position +
quaternion wxyz}`). Action: [J] in action-joint order (a gripper is one scalar, its driving joint),
in one of two modes (default: the rig's):
- "absolute": joint position targets, clipped to the limits;
- "velocity": arm joints in rad/s, the target being the joint position measured at this step plus
  velocity / control_hz (DROID's runtime turns joint velocities into targets this way); grippers
  stay absolute positions. `command_to_action` converts absolute targets into the env's mode.
Each reset draws a layout from the seed and compiles a fresh model, so a seed fixes the episode.
"""

from __future__ import annotations

import string
from typing import Any

import gymnasium
import mujoco
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike

from morphformer.embodiment.core import Embodiment
from morphformer.errors import SimError
from morphformer.sim.derive import rig_for
from morphformer.sim.robots import RobotRig
from morphformer.sim.scene import TIMESTEP, build_scene, robot_spec, target_region
from morphformer.sim.success import ProgressTracker, SuccessCriterion, SuccessTracker, body_aabb_centre, inside
from morphformer.sim.tasks import Layout, Task, get_task, sample_layout

CAMERAS = ("scene", "wrist")
OBS_MODES = ("rgb", "state")
ACTION_MODES = ("absolute", "velocity")
VELOCITY_BOUND = 3.0  # x RobotRig.max_joint_speed: the velocity action space's bound. The expert's
# targets move at most max_joint_speed but lead the measured joints (a torque-limited Panda shoulder
# lags ~0.25 rad), so its velocities reach ~2.6x; the bound must not clip them.
_POSE_AXES = ("x", "y", "z", "qw", "qx", "qy", "qz")
ENV_STATE_NAMES = tuple(f"{body}_{axis}" for body in ("object", "target") for axis in _POSE_AXES)  # [14]
HOME_NOISE = 0.03  # rad (or m) uniform jitter of the initial arm posture per seed


def resolve_embodiment(embodiment: str | Embodiment) -> Embodiment:
    if isinstance(embodiment, Embodiment):
        return embodiment
    from morphformer.embodiment import load_embodiment

    return load_embodiment(embodiment)


class PickPlaceEnv(gymnasium.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}  # noqa: RUF012 (gymnasium's; __init__ sets each env's own)

    def __init__(
        self,
        embodiment: str | Embodiment,
        task: str,
        obs_mode: str = "rgb",
        image_size: int = 64,
        control_hz: float | None = None,
        render_mode: str | None = "rgb_array",
        success: SuccessCriterion = SuccessCriterion(),
        action_mode: str | None = None,
    ):
        """control_hz, action_mode: None takes the rig's (`RobotRig.control_hz`, `.action_mode`)."""
        self.embodiment = resolve_embodiment(embodiment)
        self.task: Task = get_task(self.embodiment.name, task)
        self.rig: RobotRig = rig_for(self.embodiment)
        control_hz = self.rig.control_hz if control_hz is None else control_hz
        self.action_mode = self.rig.action_mode if action_mode is None else action_mode
        if self.action_mode not in ACTION_MODES:
            raise SimError(f"action_mode={self.action_mode!r}; choose from {', '.join(ACTION_MODES)}")
        if obs_mode not in OBS_MODES:
            raise SimError(f"obs_mode={obs_mode!r}; choose from {', '.join(OBS_MODES)}")
        if not 8 <= image_size <= 480:
            raise SimError(f"image_size={image_size}: choose 8..480 pixels")
        if not 1 <= control_hz <= 50:
            raise SimError(f"control_hz={control_hz}: choose 1..50 Hz (the benchmark uses 10-15)")
        self.obs_mode, self.image_size, self.render_mode = obs_mode, image_size, render_mode
        self.control_hz = float(control_hz)
        # An integer number of physics steps per control step, the timestep at most TIMESTEP.
        self.n_substeps = int(np.ceil(1.0 / (self.control_hz * TIMESTEP) - 1e-9))
        self.timestep = 1.0 / (self.control_hz * self.n_substeps)
        self.metadata = {**self.metadata, "render_fps": self.control_hz}
        self.max_episode_steps = round(self.task.time_limit * self.control_hz)
        self._base_spec = robot_spec(self.embodiment)
        self._tracker = SuccessTracker(success)
        self._progress = ProgressTracker()
        self.camera_names = CAMERAS
        self.model: mujoco.MjModel | None = None
        self.data: mujoco.MjData | None = None
        self.layout: Layout | None = None
        self._renderer: mujoco.Renderer | None = None
        self.episode = 0  # counts resets, so that an expert can notice a new episode

        num = self.embodiment.num_joints
        self.lower = self.embodiment.lower.astype(np.float32)
        self.upper = self.embodiment.upper.astype(np.float32)
        grippers = {arm.gripper for arm in self.rig.arms}
        self._arm = np.array([name not in grippers for name in self.embodiment.joint_names])  # [J] bool
        self._arm_mask = self._arm.astype(float)
        self.action_space = self._action_space()
        obs: dict[str, spaces.Space] = {
            "state": spaces.Box(-np.inf, np.inf, (num,), np.float32),
            "environment_state": spaces.Box(-np.inf, np.inf, (len(ENV_STATE_NAMES),), np.float32),
            "task": spaces.Text(max_length=256, charset=string.printable),
        }
        if obs_mode == "rgb":
            image = spaces.Box(0, 255, (image_size, image_size, 3), np.uint8)
            obs["images"] = spaces.Dict(dict.fromkeys(CAMERAS, image))
        else:
            pose = spaces.Box(-np.inf, np.inf, (7,), np.float32)
            obs["object_poses"] = spaces.Dict({"object": pose, "target": pose})
        self.observation_space = spaces.Dict(obs)

    def _action_space(self) -> spaces.Box:
        """Joint limits (absolute); velocity mode: +-VELOCITY_BOUND x max_joint_speed on the arm
        joints, the limits on the grippers."""
        if self.action_mode == "absolute":
            return spaces.Box(self.lower, self.upper, (len(self.lower),), np.float32)
        bound = VELOCITY_BOUND * self.rig.max_joint_speed
        low, high = np.where(self._arm, -bound, self.lower), np.where(self._arm, bound, self.upper)
        return spaces.Box(low.astype(np.float32), high.astype(np.float32), (len(low),), np.float32)

    @property
    def instruction(self) -> str:
        return self.task.instruction

    @property
    def time(self) -> float:
        return float(self.data.time) if self.data is not None else 0.0

    # --- gymnasium API --------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        rng = self.np_random
        self.layout = sample_layout(self.task, rng)
        self.model = build_scene(self._base_spec, self.embodiment, self.rig, self.layout)
        self.model.opt.timestep = self.timestep
        self.data = mujoco.MjData(self.model)
        self._cache_ids()
        home = self.home_position() + rng.uniform(-HOME_NOISE, HOME_NOISE, self.embodiment.num_joints) * self._arm_mask
        home = np.clip(home, self.lower, self.upper)
        self.data.qpos[self._qpos_adr] = home
        self._sync_mimics()
        self.data.ctrl[:] = home
        mujoco.mj_forward(self.model, self.data)
        self._tracker.reset()
        self._last_centre = self.object_centre()
        self._progress.reset(self._last_centre, self._region)
        self.episode += 1
        self.close()  # the renderer belongs to the previous model; a new one is made when needed
        return self._observation(), self._info()

    def step(self, action):
        if self.data is None:
            raise SimError("call reset() before step()")
        action = np.asarray(action, np.float64).reshape(-1)
        if action.shape != (self.embodiment.num_joints,):
            raise SimError(
                f"action has {action.shape[0]} dims; {self.embodiment.name} takes {self.embodiment.num_joints}"
            )
        if not np.all(np.isfinite(action)):
            raise SimError(f"action has non-finite values: {action}")
        self.data.ctrl[:] = self.action_to_target(action)
        mujoco.mj_step(self.model, self.data, nstep=self.n_substeps)
        centre = self.object_centre()
        success = self._update_success(centre)
        self._progress.update(centre, self._region)
        truncated = not success and self.data.time >= self.task.time_limit - 1e-9
        return self._observation(), float(success), success, truncated, self._info()

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array" or self.data is None:
            return None
        return self._render_camera("scene")

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # --- action modes ----------------------------------------------------------------------------
    def action_to_target(self, action: np.ndarray) -> np.ndarray:
        """[J] action in the env's mode -> [J] float64 absolute joint targets (what `step` commands),
        relative to the joint positions measured now; clipped to the action space, then the limits."""
        action = np.clip(np.asarray(action, np.float64), self.action_space.low, self.action_space.high)
        if self.action_mode == "velocity":
            measured = self.data.qpos[self._qpos_adr]
            action = np.where(self._arm, measured + action / self.control_hz, action)
        return np.clip(action, self.lower, self.upper)

    def command_to_action(self, target: np.ndarray) -> np.ndarray:
        """[J] absolute joint targets -> [J] float64 action in the env's mode, for the state now:
        velocity mode gives (target - measured) x control_hz on the arm joints, so that stepping
        with it commands `target` again (grippers pass through)."""
        target = np.asarray(target, np.float64)
        if self.action_mode == "absolute":
            return target.copy()
        measured = self.data.qpos[self._qpos_adr]
        return np.where(self._arm, (target - measured) * self.control_hz, target)

    # --- state, privileged information ----------------------------------------------------------
    def home_position(self) -> np.ndarray:
        """[J] the rig's home posture (grippers open), clipped to the joint limits."""
        home = np.array([self.rig.home.get(name, 0.0) for name in self.embodiment.joint_names])
        for arm in self.rig.arms:
            home[self.embodiment.joint_names.index(arm.gripper)] = arm.gripper_open
        return np.clip(home, self.lower, self.upper)

    def joint_positions(self) -> np.ndarray:
        return self.data.qpos[self._qpos_adr].astype(np.float32)

    def body_pose(self, name: str) -> np.ndarray:
        """[7] world position + quaternion (w, x, y, z) of a body."""
        body = self.model.body(name).id
        return np.concatenate([self.data.xpos[body], self.data.xquat[body]]).astype(np.float32)

    def environment_state(self) -> np.ndarray:
        """[14] float32 (ENV_STATE_NAMES): object then target container body pose, each position +
        quaternion wxyz with w >= 0 (q and -q are one rotation; one sign keeps the feature smooth)."""
        poses = [self.body_pose(name) for name in ("object", "target")]
        return np.concatenate([np.concatenate([p[:3], p[3:] * (1.0 if p[3] >= 0 else -1.0)]) for p in poses])

    def object_centre(self) -> np.ndarray:
        return body_aabb_centre(self.model, self.data, self._object_body)

    def object_speed(self) -> float:
        return float(np.linalg.norm(self.data.qvel[self._object_dof : self._object_dof + 3]))

    def target_region(self) -> tuple[np.ndarray, np.ndarray]:
        return self._region

    def set_object_state(self, pos: np.ndarray, velocity: ArrayLike = (0.0, 0.0, 0.0)) -> None:
        """Put the object's body at `pos` (world) with linear `velocity` (for tests and demos)."""
        adr = self.model.jnt_qposadr[self.model.body_jntadr[self._object_body]]
        self.data.qpos[adr : adr + 3] = pos
        self.data.qvel[self._object_dof : self._object_dof + 6] = np.concatenate([velocity, np.zeros(3)])
        mujoco.mj_forward(self.model, self.data)

    # --- internals -------------------------------------------------------------------------------
    def _cache_ids(self) -> None:
        model = self.model
        joints = [model.joint(name) for name in self.embodiment.joint_names]
        self._qpos_adr = np.array([model.jnt_qposadr[j.id] for j in joints])
        self._object_body = model.body("object").id
        self._object_dof = model.jnt_dofadr[model.body_jntadr[self._object_body]]
        self._region = target_region(self.task, self.layout)
        self._mimics = [  # (follower qpos adr, leader qpos adr, offset, ratio) from URDF mimic equalities
            (model.jnt_qposadr[model.eq_obj1id[e]], model.jnt_qposadr[model.eq_obj2id[e]], *model.eq_data[e, :2])
            for e in range(model.neq)
            if model.eq_type[e] == mujoco.mjtEq.mjEQ_JOINT
        ]

    def _sync_mimics(self) -> None:
        for follower, leader, offset, ratio in self._mimics:
            self.data.qpos[follower] = offset + ratio * self.data.qpos[leader]

    def _update_success(self, centre: np.ndarray) -> bool:
        """Speed = max(instantaneous, displacement since the last control step / its duration):
        the second catches motion between checks (a bounce, a push) that ends at rest."""
        moved = np.linalg.norm(centre - self._last_centre) * self.control_hz
        self._last_centre = centre
        speed = max(self.object_speed(), float(moved))
        return self._tracker.update(inside(centre, *self._region), speed, self.data.time)

    def _render_camera(self, camera: str) -> np.ndarray:
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, self.image_size, self.image_size)
        self._renderer.update_scene(self.data, camera=camera)
        return self._renderer.render().copy()

    def _observation(self) -> dict[str, Any]:
        obs: dict[str, Any] = {
            "state": self.joint_positions(),
            "environment_state": self.environment_state(),
            "task": self.task.instruction,
        }
        if self.obs_mode == "rgb":
            obs["images"] = {name: self._render_camera(name) for name in CAMERAS}
        else:
            obs["object_poses"] = {"object": self.body_pose("object"), "target": self.body_pose("target")}
        return obs

    def _info(self) -> dict[str, Any]:
        success = self._tracker.success
        return {
            "success": success,
            "is_success": success,
            "time_to_success": self._tracker.time_to_success,
            "max_lift": self._progress.max_lift,  # m, so far this episode
            "min_target_distance": self._progress.min_target_distance,  # m, so far this episode
            "start_target_distance": self._progress.start_target_distance,  # m, at reset
            "time": self.time,
        }


def make_env(
    embodiment: str | Embodiment,
    task: str,
    obs_mode: str = "rgb",
    image_size: int = 64,
    control_hz: float | None = None,
    action_mode: str | None = None,
    **kwargs: Any,
) -> PickPlaceEnv:
    """A `PickPlaceEnv` for a built-in embodiment/task pair (`morphformer sim list`); control_hz and
    action_mode None take the rig's defaults."""
    return PickPlaceEnv(
        embodiment,
        task,
        obs_mode=obs_mode,
        image_size=image_size,
        control_hz=control_hz,
        action_mode=action_mode,
        **kwargs,
    )


ENV_ID = "morphformer/PickPlace-v0"
if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="morphformer.sim.env:PickPlaceEnv", disable_env_checker=True)

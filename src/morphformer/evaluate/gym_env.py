"""Evaluation in any gymnasium env: an `EnvAdapter` (data, from a YAML/JSON file) says how the env's
observations become the policy's and the policy's commands the env's actions, and the trials run
in the same loop as the built-in tasks' (`rollout.evaluate_policy`: seeds, replanning, Wilson
intervals, the same result files).

    adapter = EnvAdapter.load("reacher_adapter.yaml")
    result = evaluate_env("runs/reacher", "my_sim:Reacher-v0", adapter, RolloutConfig(trials=50))

The adapter's fields (docs/design/evaluation.md has the file format):
- `state`: observation keys concatenated into the state [J], in the policy's joint order;
  `environment_state` likewise ([] = none); `images`: policy camera -> observation key; a key
  reaches into nested observations with `/` (`pixels/top`).
- `prompt` (the instruction) or `prompt_key` (the observation key that holds it).
- `action`: what the env's action is, in the policy's joint order: `absolute` joint targets,
  `delta` (target minus the joints measured now) or `velocity` (rad/s, over `control_hz`).
  `gripper`: one joint's value mapped linearly from the policy's range to the env's, passed as is.
- `success`: `terminated` (the env's terminated flag) or `info:KEY` (a true `info[KEY]`); a trial
  ends at its first success, when the env ends it, or at `--max-steps`.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import gymnasium
import numpy as np

from morphformer.errors import ConfigError
from morphformer.evaluate.rollout import ChunkPolicy, Condition, RolloutConfig, TaskResult, evaluate_policy

ENV_ACTIONS = ("absolute", "delta", "velocity")


@dataclass(frozen=True)
class GripperMap:
    """One policy joint sent to the env as `env_range` mapped linearly from `policy_range` (both
    (open, closed)), clipped; it is not converted to deltas or velocities."""

    joint: str
    policy_range: tuple[float, float]
    env_range: tuple[float, float]

    def __post_init__(self) -> None:
        for name in ("policy_range", "env_range"):
            values = getattr(self, name)
            if len(values) != 2 or not all(np.isfinite(values)):
                raise ConfigError(f"gripper.{name} must be two finite numbers (open, closed), got {list(values)}")
        if self.policy_range[0] == self.policy_range[1]:
            raise ConfigError(f"gripper.policy_range {list(self.policy_range)}: open and closed must differ")

    def to_env(self, value: float) -> float:
        (p0, p1), (e0, e1) = self.policy_range, self.env_range
        share = np.clip((value - p0) / (p1 - p0), 0.0, 1.0)
        return float(e0 + share * (e1 - e0))


@dataclass(frozen=True)
class EnvAdapter:
    """How one gymnasium env's observations, actions and success map to the policy's (the
    module's docstring and docs/design/evaluation.md describe each field)."""

    state: tuple[str, ...]
    prompt: str = ""
    prompt_key: str | None = None
    environment_state: tuple[str, ...] = ()
    images: dict[str, str] = field(default_factory=dict)
    action: Literal["absolute", "delta", "velocity"] = "absolute"
    control_hz: float | None = None  # Hz: velocities <-> targets (and the time-to-success)
    gripper: GripperMap | None = None
    success: str = "terminated"  # or "info:KEY"
    task: str = ""  # the task's name in the results ("" = the env id)

    def __post_init__(self) -> None:
        if not self.state or not all(isinstance(k, str) and k for k in self.state):
            raise ConfigError(f"state must name the observation key(s) of the joint positions, got {list(self.state)}")
        if bool(self.prompt) == bool(self.prompt_key):
            raise ConfigError(
                "give one of prompt (the instruction text) or prompt_key (the observation key holding it)"
            )
        if self.action not in ENV_ACTIONS:
            raise ConfigError(f"action {self.action!r}: choose {', '.join(ENV_ACTIONS)} (what the env's action is)")
        if self.control_hz is not None and not (np.isfinite(self.control_hz) and self.control_hz > 0):
            raise ConfigError(f"control_hz must be a positive number of env steps per second, got {self.control_hz}")
        if self.success != "terminated" and not (self.success.startswith("info:") and len(self.success) > 5):
            raise ConfigError(f"success {self.success!r}: give 'terminated' or 'info:KEY' (a true info[KEY])")
        if "/" in self.task or ":" in self.task:
            raise ConfigError(f"task {self.task!r}: a name for the result files, without '/' or ':'")

    @classmethod
    def from_dict(cls, data: Any, source: str = "adapter") -> EnvAdapter:
        from morphformer.decoding import decode

        if not isinstance(data, dict):
            raise ConfigError(f"{source}: expected a mapping of adapter fields (state, prompt, action, success, ...)")
        lists = {k: [data[k]] for k in ("state", "environment_state") if isinstance(data.get(k), str)}
        return decode(cls, {**data, **lists}, source)

    @classmethod
    def load(cls, path: str | Path) -> EnvAdapter:
        """A .yaml/.yml/.json adapter file."""
        from morphformer.train.config import read_config_file

        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"--adapter {path}: no such file; write the adapter (docs/design/evaluation.md)")
        return cls.from_dict(read_config_file(path), str(path))

    def policy_observation(self, obs: Any) -> dict[str, Any]:
        """The env's observation -> the policy's `{"state", "images", "task"}` (+ "environment_state")."""
        out: dict[str, Any] = {
            "state": _concatenated(obs, self.state),
            "images": {camera: np.asarray(_lookup(obs, key)) for camera, key in self.images.items()},
            "task": str(_lookup(obs, self.prompt_key)) if self.prompt_key else self.prompt,
        }
        if self.environment_state:
            out["environment_state"] = _concatenated(obs, self.environment_state)
        return out

    def env_action(
        self, command: np.ndarray, state: np.ndarray, command_mode: str, joints: tuple[str, ...]
    ) -> np.ndarray:
        """One row of the policy's chunk ([J] targets, or velocities for `command_mode="velocity"`)
        at measured joints `state` [J] -> the env's action [J]."""
        command, state = np.asarray(command, np.float64), np.asarray(state, np.float64)
        if self.action == command_mode:
            action = command.copy()
        elif command_mode == "velocity":  # the env takes targets or their increments
            step = command / self.control_hz
            action = step if self.action == "delta" else state + step
        else:  # targets -> the env's increments or velocities
            action = command - state if self.action == "delta" else (command - state) * self.control_hz
        if self.gripper is not None:
            index = joints.index(self.gripper.joint)
            action[index] = self.gripper.to_env(float(command[index]))
        return action.astype(np.float32)

    def succeeded(self, terminated: bool, info: Mapping[str, Any]) -> bool:
        return bool(terminated) if self.success == "terminated" else bool(info.get(self.success.removeprefix("info:")))

    def check_binding(self, command_mode: str, joints: tuple[str, ...]) -> None:
        """What the adapter needs of the policy it drives: a control rate to convert between
        velocities and targets, and a gripper joint the policy has."""
        if (command_mode == "velocity") != (self.action == "velocity") and self.control_hz is None:
            raise ConfigError(
                f"the policy commands {command_mode} but the env takes {self.action} actions: "
                "set control_hz (env steps per second) in the adapter to convert"
            )
        if self.gripper is not None and self.gripper.joint not in joints:
            raise ConfigError(
                f"gripper.joint {self.gripper.joint!r} is not a joint of the policy ({', '.join(joints)})"
            )


def _lookup(obs: Any, key: str) -> Any:
    """`obs[a][b]` for the key `a/b`; one line naming what the observation has where it is missing."""
    node = obs
    for depth, part in enumerate(key.split("/")):
        if not isinstance(node, Mapping) or part not in node:
            where = "/".join(key.split("/")[:depth]) or "the observation"
            has = ", ".join(map(str, node)) if isinstance(node, Mapping) else type(node).__name__
            raise ConfigError(f"adapter key {key!r}: {where} has no {part!r} (it has {has}); fix the adapter")
        node = node[part]
    return node


def _concatenated(obs: Any, keys: tuple[str, ...]) -> np.ndarray:
    return np.concatenate([np.asarray(_lookup(obs, key), np.float32).reshape(-1) for key in keys])


class AdaptedEnv(gymnasium.Wrapper):
    """A gymnasium env seen through an adapter in the built-in sim's convention: observations
    `{"state", "images", "task"}`, actions the policy's chunk rows, `info["success"]` and
    `info["time_to_success"]`, and terminated at the first success."""

    def __init__(self, env: gymnasium.Env, adapter: EnvAdapter, command_mode: str, joints: tuple[str, ...]):
        super().__init__(env)
        self.adapter, self.command_mode, self.joints = adapter, command_mode, joints
        self.steps, self._state = 0, None
        fps = env.metadata.get("render_fps")
        self.hz = adapter.control_hz or (float(fps) if fps else None)
        shape = getattr(env.action_space, "shape", None)
        if shape is not None and shape != (len(joints),):
            raise ConfigError(
                f"the env's action space has shape {shape} but the policy drives {len(joints)} joints "
                f"({', '.join(joints)}); the adapter sends actions in the policy's joint order"
            )

    def _observation(self, obs: Any) -> dict[str, Any]:
        out = self.adapter.policy_observation(obs)
        if out["state"].shape != (len(self.joints),):
            raise ConfigError(
                f"adapter state {list(self.adapter.state)} gives {out['state'].shape[0]} values but the policy "
                f"has {len(self.joints)} joints ({', '.join(self.joints)})"
            )
        self._state = out["state"]
        return out

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self.steps = 0
        return self._observation(obs), {**info, "success": False}

    def step(self, command):
        action = self.adapter.env_action(command, self._state, self.command_mode, self.joints)
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.steps += 1
        success = self.adapter.succeeded(terminated, info)
        time = self.steps / self.hz if success and self.hz else None
        return (
            self._observation(obs),
            reward,
            terminated or success,
            truncated,
            {**info, "success": success, "time_to_success": time},
        )


def make_gym_env(env: str, env_kwargs: Mapping[str, Any] | None = None) -> gymnasium.Env:
    """`MODULE:ENV_ID` (MODULE imported first: it registers the env) or a registered `ENV_ID`."""
    module, _, env_id = env.rpartition(":")
    if module:
        try:
            importlib.import_module(module)
        except ImportError as err:
            raise ConfigError(f"--env {env}: cannot import {module!r} ({err}); install it or fix the name") from None
    if env_id not in gymnasium.registry:
        close = [name for name in gymnasium.registry if env_id.lower() in name.lower()][:5]
        raise ConfigError(
            f"--env {env}: no gymnasium env {env_id!r} is registered"
            + (f" (close: {', '.join(close)})" if close else "; name the module that registers it as MODULE:ENV_ID")
        )
    try:
        return gymnasium.make(env_id, **dict(env_kwargs or {}))
    except TypeError as err:
        raise ConfigError(f"--env-kwargs {dict(env_kwargs or {})}: {env_id} refuses them ({err})") from None


def task_name(env: str, adapter: EnvAdapter) -> str:
    """The task's name in the result files: the adapter's `task`, else the env id (`/` as `_`)."""
    return adapter.task or env.rpartition(":")[2].replace("/", "_")


@dataclass(frozen=True)
class GymEnvs:
    """The `EnvSource` of a gymnasium env behind an adapter (picklable: workers build their own)."""

    env: str  # MODULE:ENV_ID
    adapter: EnvAdapter
    env_kwargs: dict[str, Any] = field(default_factory=dict)

    def __call__(self, embodiment: str, task: str, config: RolloutConfig, policy: ChunkPolicy):
        joints = tuple(policy.embodiments[embodiment].joint_names)
        mode = policy.command_mode(embodiment) if hasattr(policy, "command_mode") else "absolute"
        self.adapter.check_binding(mode, joints)
        return lambda: AdaptedEnv(make_gym_env(self.env, self.env_kwargs), self.adapter, mode, joints)

    def check(self, max_steps: int | None) -> None:
        """Before any policy loads: the env builds, and trials end (a time limit or --max-steps)."""
        env = make_gym_env(self.env, self.env_kwargs)
        try:
            if max_steps is None and (env.spec is None or env.spec.max_episode_steps is None):
                raise ConfigError(f"--env {self.env} has no time limit of its own; give --max-steps")
        finally:
            env.close()


def checkpoint_condition(envs: GymEnvs, checkpoint: Path, embodiment: str | None) -> Condition:
    """(the checkpoint's embodiment, the env's task name)."""
    from morphformer.train.checkpoint import stored_embodiments

    names = [e.name for e in stored_embodiments(checkpoint).values()]
    embodiment = embodiment or (names[0] if len(names) == 1 else None)
    if embodiment not in names:
        raise ConfigError(f"checkpoint {checkpoint} drives {', '.join(names)}: pass --embodiment (one of them)")
    return embodiment, task_name(envs.env, envs.adapter)


def evaluate_env(
    policy: ChunkPolicy | str | Path,
    env: str,
    adapter: EnvAdapter | str | Path,
    config: RolloutConfig = RolloutConfig(),
    env_kwargs: Mapping[str, Any] | None = None,
    embodiment: str | None = None,
) -> TaskResult:
    """Seeded trials of a policy (or a checkpoint folder) in a gymnasium env (`MODULE:ENV_ID`)
    through an adapter (or its file): the loop, statistics and `TaskResult` of the built-in tasks."""
    from morphformer.evaluate.commands import check_checkpoint
    from morphformer.evaluate.periodic import CheckpointLoader

    adapter = adapter if isinstance(adapter, EnvAdapter) else EnvAdapter.load(adapter)
    envs = GymEnvs(env, adapter, dict(env_kwargs or {}))
    envs.check(config.max_steps)
    if isinstance(policy, (str, Path)):
        checkpoint = check_checkpoint(Path(policy))
        condition = checkpoint_condition(envs, checkpoint, embodiment)
        policy = CheckpointLoader(checkpoint)
    else:
        condition = (embodiment or policy.default_embodiment, task_name(env, adapter))
    return evaluate_policy(policy, [condition], config, envs)[condition]

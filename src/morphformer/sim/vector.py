"""Many `PickPlaceEnv`s stepped in one process, observations batched (for evaluation).

Unlike gymnasium's vector envs there is no auto-reset: an episode that ends (success or time
limit) stays finished, its last observation repeated, until the next `reset`, so that a batch of
seeded evaluation episodes runs to completion in lock-step.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from morphformer.sim.env import PickPlaceEnv, make_env


def stack_observations(observations: list[dict[str, Any]]) -> dict[str, Any]:
    """Per-env observations -> `{"state": [n, J], "environment_state": [n, 14], "images": {cam:
    [n, H, W, 3]}, "task": [n] str, "object_poses": {name: [n, 7]}}` (keys as present)."""
    batch: dict[str, Any] = {
        "state": np.stack([o["state"] for o in observations]),
        "task": [o["task"] for o in observations],
    }
    if "environment_state" in observations[0]:
        batch["environment_state"] = np.stack([o["environment_state"] for o in observations])
    for key in ("images", "object_poses"):
        if key in observations[0]:
            batch[key] = {name: np.stack([o[key][name] for o in observations]) for name in observations[0][key]}
    return batch


class VectorEnv:
    def __init__(self, envs: list[PickPlaceEnv]):
        if not envs:
            raise ValueError("VectorEnv needs at least one env")
        self.envs = envs
        self.done = np.ones(len(envs), bool)
        self._last: list[dict[str, Any]] = []
        self._infos: list[dict[str, Any]] = []

    @classmethod
    def make(cls, num_envs: int, embodiment, task: str, **kwargs: Any) -> VectorEnv:
        """`num_envs` copies of `make_env(embodiment, task, **kwargs)`."""
        return cls([make_env(embodiment, task, **kwargs) for _ in range(num_envs)])

    @property
    def num_envs(self) -> int:
        return len(self.envs)

    def reset(self, seeds: list[int]) -> tuple[dict[str, Any], list[dict[str, Any]]]:
        if len(seeds) != self.num_envs:
            raise ValueError(f"{len(seeds)} seeds for {self.num_envs} envs")
        results = [env.reset(seed=int(seed)) for env, seed in zip(self.envs, seeds, strict=True)]
        self._last, self._infos = [obs for obs, _ in results], [info for _, info in results]
        self.done[:] = False
        return stack_observations(self._last), list(self._infos)

    def step(self, actions: np.ndarray) -> tuple[dict[str, Any], np.ndarray, np.ndarray, np.ndarray, list[dict]]:
        """actions: [n, J]. Returns batched obs, rewards [n], terminated [n], truncated [n], infos;
        finished envs are not stepped (reward 0, their flags as they ended)."""
        actions = np.asarray(actions)
        rewards = np.zeros(self.num_envs)
        terminated = np.array([info.get("success", False) for info in self._infos], bool) & self.done
        truncated = self.done & ~terminated
        for i, env in enumerate(self.envs):
            if self.done[i]:
                continue
            obs, rewards[i], terminated[i], truncated[i], info = env.step(actions[i])
            self._last[i], self._infos[i] = obs, info
            self.done[i] = terminated[i] or truncated[i]
        return stack_observations(self._last), rewards, terminated, truncated, list(self._infos)

    def close(self) -> None:
        for env in self.envs:
            env.close()

"""MuJoCo pick-and-place benchmark: scenes, tasks, success, gymnasium env, scripted experts.

Offscreen rendering needs a headless GL: EGL by default (set `MUJOCO_GL=osmesa` where EGL is
missing); it has to be chosen before `mujoco` is imported, hence here.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from morphformer.sim.env import ENV_ID, PickPlaceEnv, make_env
from morphformer.sim.expert import make_expert
from morphformer.sim.success import SuccessCriterion
from morphformer.sim.tasks import TASKS, Task, get_task

__all__ = ["ENV_ID", "TASKS", "PickPlaceEnv", "SuccessCriterion", "Task", "get_task", "make_env", "make_expert"]

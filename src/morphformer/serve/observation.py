"""openpi client requests -> the observation dict our policies take (`RobotPolicy.infer`).

A request is a flat dict (openpi convention). Keys we read, for a policy whose cameras are
`spec.cameras` (the first is the base/exterior camera) and whose state has `spec.state_dim`:

| our field           | request keys, first present wins                                           |
|---------------------|----------------------------------------------------------------------------|
| `state` [J] float32 | `observation/state`; or DROID's `observation/joint_position` [7] followed by `observation/gripper_position` [1] |
| `images[cam]`       | `observation/images/<cam>`, `observation/<cam>`; base camera also `observation/exterior_image_1_left` (DROID, sim-evals), `observation/image` (openpi LIBERO/ALOHA examples); wrist camera also `observation/wrist_image_left` (DROID), `observation/wrist_image` |
| `task` str          | `prompt`                                                                   |
| `environment_state` [E] float32 | `observation/environment_state` (state-track policies: object and target poses; required, of width E, when the policy reads it) |

Images are H x W x 3 (or 3 x H x W) uint8, or float in [0, 1]; the policy's own transform
resizes them. Other keys are ignored, as openpi's input transforms ignore them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from morphformer.errors import RequestError

MAX_PROMPT_CHARS = 2_000
ENV_STATE_KEY = "observation/environment_state"
DROID_STATE_KEYS = ("observation/joint_position", "observation/gripper_position")
BASE_CAMERA_ALIASES = ("observation/exterior_image_1_left", "observation/image")
WRIST_CAMERA_ALIASES = ("observation/wrist_image_left", "observation/wrist_image")


@dataclass(frozen=True)
class ObservationSpec:
    """What the served policy consumes: its state width and camera names (base camera first)."""

    state_dim: int
    cameras: tuple[str, ...]
    env_state_dim: int = 0  # E > 0: the policy reads an environment state of E values (0: none)

    @property
    def wrist_camera(self) -> str | None:
        return next((c for c in self.cameras if "wrist" in c), None)

    def image_keys(self, camera: str) -> tuple[str, ...]:
        keys = (f"observation/images/{camera}", f"observation/{camera}")
        if camera == self.cameras[0]:
            keys += BASE_CAMERA_ALIASES
        if camera == self.wrist_camera:
            keys += WRIST_CAMERA_ALIASES
        return keys


def _first_present(request: dict, keys: tuple[str, ...]) -> tuple[str, Any] | None:
    return next(((k, request[k]) for k in keys if k in request), None)


def _state(request: dict, spec: ObservationSpec) -> np.ndarray:
    if "observation/state" in request:
        key, parts = "observation/state", [request["observation/state"]]
    elif all(k in request for k in DROID_STATE_KEYS):
        key, parts = " + ".join(DROID_STATE_KEYS), [request[k] for k in DROID_STATE_KEYS]
    else:
        raise RequestError(
            f"request has no state: send 'observation/state' ({spec.state_dim} floats) or DROID's {' and '.join(map(repr, DROID_STATE_KEYS))}"
        )
    state = np.concatenate([_numeric_vector(key, part) for part in parts]).astype(np.float32)
    if state.shape != (spec.state_dim,):
        raise RequestError(f"{key!r} has {state.shape[0]} values; this policy's state has {spec.state_dim}")
    if not np.isfinite(state).all():
        raise RequestError(f"{key!r} contains NaN or inf")
    return state


def _numeric_vector(key: str, value: Any) -> np.ndarray:
    try:
        array = np.asarray(value)
    except ValueError as err:  # ragged nested lists
        raise RequestError(f"{key!r} must be a flat numeric array: {err}") from err
    if array.dtype.kind not in "biuf" or array.ndim > 1:
        raise RequestError(f"{key!r} must be a flat numeric array, got dtype {array.dtype} and shape {array.shape}")
    return array.reshape(-1)


def _image(key: str, value: Any) -> np.ndarray:
    if not isinstance(value, np.ndarray):
        raise RequestError(f"{key!r} must be a numpy image array, got {type(value).__name__}")
    if value.ndim != 3 or 3 not in (value.shape[0], value.shape[-1]):
        raise RequestError(f"{key!r} must be H x W x 3 or 3 x H x W, got shape {value.shape}")
    image = value if value.shape[-1] == 3 else np.moveaxis(value, 0, -1)
    if image.shape[0] < 1 or image.shape[1] < 1:
        raise RequestError(
            f"{key!r} is an empty image ({image.shape[0]} x {image.shape[1]} pixels); send at least 1 x 1"
        )
    if image.dtype == np.uint8:
        return np.array(image)  # a writable copy: decoded arrays are read-only views of the frame
    if image.dtype.kind == "f" and np.isfinite(image).all() and image.min() >= 0.0 and image.max() <= 1.0:
        return (image * 255.0).round().astype(np.uint8)
    raise RequestError(f"{key!r} must be uint8, or float in [0, 1]; got {image.dtype}")


def request_to_observation(request: Any, spec: ObservationSpec) -> dict:
    """One decoded request -> `{"state": [J] float32, "images": {cam: [h, w, 3] uint8}, "task": str}`."""
    if not isinstance(request, dict):
        raise RequestError(f"request must be a map of observation keys, got {type(request).__name__}")
    prompt = request.get("prompt")
    if not isinstance(prompt, str) or not prompt.strip():
        raise RequestError("request needs 'prompt': the task instruction as a non-empty string")
    if len(prompt) > MAX_PROMPT_CHARS:
        raise RequestError(f"'prompt' has {len(prompt)} characters; the limit is {MAX_PROMPT_CHARS}")
    images = {}
    for camera in spec.cameras:
        found = _first_present(request, spec.image_keys(camera))
        if found is None:
            raise RequestError(
                f"request has no image for camera {camera!r}: send one of {', '.join(map(repr, spec.image_keys(camera)))}"
            )
        images[camera] = _image(*found)
    observation = {"state": _state(request, spec), "images": images, "task": prompt}
    if ENV_STATE_KEY in request:
        env_state = _numeric_vector(ENV_STATE_KEY, request[ENV_STATE_KEY]).astype(np.float32)
        if not np.isfinite(env_state).all():
            raise RequestError(f"{ENV_STATE_KEY!r} contains NaN or inf")
        if spec.env_state_dim and env_state.shape != (spec.env_state_dim,):
            raise RequestError(
                f"{ENV_STATE_KEY!r} has {env_state.shape[0]} values; this policy's has {spec.env_state_dim}"
            )
        observation["environment_state"] = env_state
    elif spec.env_state_dim:
        raise RequestError(
            f"this policy reads the environment state (object and target poses): send {ENV_STATE_KEY!r} "
            f"({spec.env_state_dim} floats)"
        )
    return observation

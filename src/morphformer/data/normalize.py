"""Per-embodiment quantile normalisation: q01 -> -1, q99 -> +1, for state, actions (as the model
predicts them, data/actions.py) and the environment state when there is one
(docs/design/training.md, "Normalisation").

Statistics are computed once over the training data (a seeded sample of at most
`max_samples` frames when the dataset is larger) and saved as `norm_stats.json` next to
the checkpoint. Degenerate ranges (q99 - q01 < `MIN_RANGE`, e.g. a joint that never moves
in the data) would blow values up; such dims keep unit scale and are only centred:
`x_norm = x - (q01 + q99) / 2`, so the map stays invertible and a constant dim becomes 0.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from morphformer.errors import CheckpointError

MIN_RANGE = 1e-4  # q99 - q01 below this is treated as a constant dim (unit scale, centred only)
# |q01|, |q99| above this are no robot quantity (joint angles, positions in metres) and would
# overflow float32 when actions are unnormalised.
MAX_QUANTILE = 1e9
NORM_STATS_FILE = "norm_stats.json"
STATS_KEYS = ("state", "action", "env_state")


@dataclass(frozen=True)
class QuantileStats:
    """q01, q99: [D] float64, one entry per real dim."""

    q01: np.ndarray
    q99: np.ndarray

    @classmethod
    def from_data(cls, values: np.ndarray, max_samples: int = 100_000, seed: int = 0) -> QuantileStats:
        """values: [N, D] -> q01/q99 over N (a seeded subsample of `max_samples` rows when N is larger)."""
        values = np.asarray(values, np.float64).reshape(len(values), -1)
        if len(values) > max_samples:
            values = values[np.random.default_rng(seed).choice(len(values), max_samples, replace=False)]
        q01, q99 = np.nanquantile(values, [0.01, 0.99], axis=0)  # a NaN frame is the batch check's to report
        return cls(q01=q01, q99=q99)

    @property
    def dim(self) -> int:
        return len(self.q01)

    @cached_property  # once per stats: the loader normalises every sample
    def _centre_scale(self) -> tuple[np.ndarray, np.ndarray]:
        span = self.q99 - self.q01
        half_span = np.where(span < MIN_RANGE, 1.0, span / 2)
        return (self.q01 + self.q99) / 2, half_span

    def normalize(self, x: np.ndarray) -> np.ndarray:
        """[..., D] robot units -> [..., D], [q01, q99] mapped to [-1, 1] (not clipped)."""
        centre, half_span = self._centre_scale
        return ((x - centre) / half_span).astype(np.float32)

    def unnormalize(self, x: np.ndarray) -> np.ndarray:
        """Inverse of `normalize`: [..., D] -> robot units, float32."""
        centre, half_span = self._centre_scale
        return (np.asarray(x, np.float64) * half_span + centre).astype(np.float32)

    def to_json(self) -> dict:
        return {"q01": self.q01.tolist(), "q99": self.q99.tolist()}

    @classmethod
    def from_json(cls, data: Any, where: str = "stats") -> QuantileStats:
        """`{"q01": [D], "q99": [D]}` -> QuantileStats; ValueError unless both are lists of D >= 1
        finite numbers within ±MAX_QUANTILE with q01 <= q99."""
        if not isinstance(data, dict) or set(data) != {"q01", "q99"}:
            raise ValueError(f"{where} must be {{'q01': [...], 'q99': [...]}}")
        for key in ("q01", "q99"):
            values = data[key]
            if not isinstance(values, list) or not values:
                raise ValueError(f"{where}.{key} must be a non-empty list of numbers")
            if not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and abs(v) <= MAX_QUANTILE
                for v in values
            ):
                raise ValueError(f"{where}.{key} holds a value that is not a finite number within ±{MAX_QUANTILE:g}")
        q01, q99 = np.asarray(data["q01"], np.float64), np.asarray(data["q99"], np.float64)
        if len(q01) != len(q99):
            raise ValueError(f"{where}: q01 has {len(q01)} values, q99 {len(q99)}")
        if (q01 > q99).any():
            i = int(np.flatnonzero(q01 > q99)[0])
            raise ValueError(f"{where} dim {i}: q01 {q01[i]:g} > q99 {q99[i]:g}")
        return cls(q01=q01, q99=q99)


@dataclass(frozen=True)
class EmbodimentStats:
    """The normaliser of one embodiment: state [J], action [J] and environment state [E] statistics."""

    state: QuantileStats
    action: QuantileStats
    env_state: QuantileStats | None = None

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], max_samples: int = 100_000, seed: int = 0) -> EmbodimentStats:
        """{"state": [N, J], "action": [M, J], optional "env_state": [N, E]} -> the statistics of each."""
        return cls(**{key: QuantileStats.from_data(values, max_samples, seed) for key, values in arrays.items()})

    def to_json(self) -> dict:
        return {key: getattr(self, key).to_json() for key in STATS_KEYS if getattr(self, key) is not None}


def save_norm_stats(stats: dict[str, EmbodimentStats], directory: Path) -> Path:
    path = Path(directory) / NORM_STATS_FILE
    path.write_text(json.dumps({name: s.to_json() for name, s in stats.items()}, indent=1))
    return path


def load_norm_stats(directory: Path) -> dict[str, EmbodimentStats]:
    """`norm_stats.json` -> statistics by embodiment name: each holds `state` and `action` (and
    optionally `env_state`), each valid for `QuantileStats.from_json`; anything else is a CheckpointError."""
    path = Path(directory) / NORM_STATS_FILE
    try:
        data = json.loads(path.read_text())
        if not isinstance(data, dict):
            raise ValueError(f"expected a mapping of embodiment names, got {type(data).__name__}")
        out = {}
        for name, stats in data.items():
            if not isinstance(stats, dict) or not {"state", "action"} <= set(stats) <= set(STATS_KEYS):
                raise ValueError(f"{name!r} must hold 'state', 'action' (and optionally 'env_state')")
            out[name] = EmbodimentStats(
                **{key: QuantileStats.from_json(v, f"{name}.{key}") for key, v in stats.items()}
            )
        return out
    except (OSError, ValueError, RecursionError) as err:
        raise CheckpointError(
            f"{path}: unreadable normalisation statistics ({' '.join(str(err).split())[:300]}); "
            "the checkpoint is corrupt, use an earlier one"
        ) from None

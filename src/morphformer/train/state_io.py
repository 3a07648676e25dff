"""Training state without pickle: tensors in a safetensors file, everything else as JSON in its header.

`save_state(tree, path)` takes nested dicts (str or int keys), lists, tuples, None, bool, int,
float, str and torch tensors (an optimizer's or LR scheduler's `state_dict()`, RNG states as
plain lists). Each tensor is stored as `t<N>` in the safetensors file; the tree, with
`{"__tensor__": "t<N>"}` in the tensors' places, is the JSON string of the header's metadata key
`morphformer.state`. `load_state(path)` reads both back exactly (same dtypes and bits; JSON
floats round-trip exactly). Loading parses JSON and raw tensor bytes only: a file from someone
else cannot run code (unlike the pickle files torch saves by default), and a file that is not this
format is a `CheckpointError`.
"""

from __future__ import annotations

import json
import random
from pathlib import Path
from typing import Any

import numpy as np
import torch

from morphformer.errors import CheckpointError

METADATA_KEY = "morphformer.state"
_MARKERS = ("__tensor__", "__tuple__", "__dict__")


def _encode(value: Any, tensors: dict[str, torch.Tensor]) -> Any:
    if isinstance(value, torch.Tensor):
        key = f"t{len(tensors)}"
        tensor = value.detach().cpu().contiguous()
        if tensor.untyped_storage().nbytes() != tensor.numel() * tensor.element_size():
            tensor = tensor.clone()  # a view into a larger storage: safetensors refuses shared storage
        tensors[key] = tensor
        return {"__tensor__": key}
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, tuple):
        return {"__tuple__": [_encode(v, tensors) for v in value]}
    if isinstance(value, list):
        return [_encode(v, tensors) for v in value]
    if isinstance(value, dict):
        if all(isinstance(k, str) and k not in _MARKERS for k in value):
            return {k: _encode(v, tensors) for k, v in value.items()}
        if not all(isinstance(k, (str, int)) and not isinstance(k, bool) for k in value):
            raise TypeError(f"cannot store a dict with keys of types {sorted({type(k).__name__ for k in value})}")
        return {"__dict__": [[k, _encode(v, tensors)] for k, v in value.items()]}
    raise TypeError(
        f"cannot store a {type(value).__name__} in a checkpoint's training state (plain types and tensors only)"
    )


def save_state(tree: Any, path: Path) -> None:
    from safetensors.torch import save_file

    tensors: dict[str, torch.Tensor] = {}
    encoded = _encode(tree, tensors)
    save_file(tensors, str(path), metadata={METADATA_KEY: json.dumps(encoded)})


class _Malformed(Exception):
    pass


def _decode(value: Any, tensors: dict[str, torch.Tensor]) -> Any:
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, list):
        return [_decode(v, tensors) for v in value]
    if not isinstance(value, dict):
        raise _Malformed(f"unexpected JSON value {type(value).__name__}")
    if len(value) == 1 and next(iter(value)) in _MARKERS:
        ((marker, inner),) = value.items()
        if marker == "__tensor__":
            if not isinstance(inner, str) or inner not in tensors:
                raise _Malformed(f"tensor {inner!r} is not in the file")
            return tensors[inner]
        if not isinstance(inner, list):
            raise _Malformed(f"{marker} holds a {type(inner).__name__}, not a list")
        if marker == "__tuple__":
            return tuple(_decode(v, tensors) for v in inner)
        pairs = {}
        for pair in inner:
            if not (
                isinstance(pair, list)
                and len(pair) == 2
                and isinstance(pair[0], (str, int))
                and not isinstance(pair[0], bool)
            ):
                raise _Malformed("a __dict__ entry is not a [key, value] pair")
            pairs[pair[0]] = _decode(pair[1], tensors)
        return pairs
    return {k: _decode(v, tensors) for k, v in value.items()}


def load_state(path: Path) -> Any:
    """The tree `save_state` wrote; CheckpointError for a missing, corrupt or foreign file."""
    from safetensors import SafetensorError, safe_open

    path = Path(path)
    corrupt = f"{path}: unreadable training state"
    try:
        with safe_open(str(path), framework="pt") as f:
            metadata = f.metadata() or {}
            tensors = {key: f.get_tensor(key) for key in f.keys()}  # noqa: SIM118 (safe_open is no dict)
    except FileNotFoundError:
        raise CheckpointError(f"{path}: missing; the checkpoint is incomplete, use an earlier one") from None
    except (OSError, SafetensorError, ValueError, RuntimeError) as err:
        raise CheckpointError(
            f"{corrupt} ({' '.join(str(err).split())}); the checkpoint is corrupt, use an earlier one"
        ) from None
    if METADATA_KEY not in metadata:
        raise CheckpointError(f"{corrupt} (no {METADATA_KEY!r} header); the checkpoint is corrupt, use an earlier one")
    try:
        return _decode(json.loads(metadata[METADATA_KEY]), tensors)
    except (ValueError, _Malformed, RecursionError) as err:
        raise CheckpointError(f"{corrupt} ({err}); the checkpoint is corrupt, use an earlier one") from None


# ---- RNG states, stored the same way -----------------------------------------------------


def rng_state() -> dict:
    """This process's RNG states as tensors and plain lists/ints/floats (no numpy, no pickle)."""
    kind, keys, pos, has_gauss, cached_gaussian = np.random.get_state()
    version, internal, gauss_next = random.getstate()
    return {
        "torch": torch.get_rng_state(),
        "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else [],
        "numpy": [str(kind), [int(k) for k in keys], int(pos), int(has_gauss), float(cached_gaussian)],
        "python": [int(version), [int(i) for i in internal], gauss_next],
    }


def set_rng_state(state: dict) -> None:
    """Restores `rng_state()`; a malformed state is a CheckpointError (nothing is set)."""
    try:
        kind, keys, pos, has_gauss, cached_gaussian = state["numpy"]
        numpy_state = (str(kind), np.asarray(keys, dtype=np.uint32), int(pos), int(has_gauss), float(cached_gaussian))
        version, internal, gauss_next = state["python"]
        python_state = (
            int(version),
            tuple(int(i) for i in internal),
            None if gauss_next is None else float(gauss_next),
        )
        torch_state, cuda_state = state["torch"], list(state["cuda"])
        if not isinstance(torch_state, torch.Tensor) or not all(isinstance(t, torch.Tensor) for t in cuda_state):
            raise TypeError("torch RNG states are not tensors")
    except (KeyError, TypeError, ValueError, OverflowError) as err:
        raise CheckpointError(
            f"unusable RNG state in the checkpoint ({type(err).__name__}: {err}); the checkpoint is corrupt, use an earlier one"
        ) from None
    torch.set_rng_state(torch_state)
    if cuda_state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(cuda_state)
    np.random.set_state(numpy_state)
    random.setstate(python_state)

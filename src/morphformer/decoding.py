"""Typed configs from plain data (a YAML/JSON mapping, command-line values), with draccus.

`decode(cls, data, source)` builds a config dataclass, its nested ones included, from a mapping:
draccus converts each value to its field's type and each class's `__post_init__` checks its own
values. Any problem is one `ConfigError` line naming the field's path (`model.morphology: chunks
must be one of 1, 2, 4, 8, 16, got 3`). Three draccus habits are refused here, for our classes
only (`register_strict`): text where a list belongs (draccus would read `scene` as the tuple of
its letters), a bool where a number belongs (draccus would read `true` as 1), and a list for
`DatasetSpec.action_key` (draccus would turn it into its text).
"""

from __future__ import annotations

import dataclasses
import functools
import re
import typing
from collections.abc import Sequence
from typing import Any

import draccus
from draccus.parsers.decoding import decode_dataclass
from draccus.utils import DecodingError, ParsingError

from morphformer.data.dataset import DatasetSpec
from morphformer.errors import ConfigError
from morphformer.model.configuration import GemmaConfig, MorphologyConfig, Pi05Config, SiglipConfig


def decode[T](cls: type[T], data: Any, source: str) -> T:
    """`data` as a `cls`; ConfigError `<source>: <field path>: <problem>` otherwise."""
    try:
        return draccus.decode(cls, data)
    except ConfigError as err:
        raise ConfigError(f"{source}: {err}") from None
    except ParsingError as err:
        raise ConfigError(f"{source}: {_reason(err)}") from None


def _reason(err: ParsingError) -> str:
    """One line from draccus's error: the field's path, then the config class's own ConfigError
    where one caused it, else draccus's words."""
    path = ".".join(getattr(err, "key_path", ()))
    cause = err.__cause__
    while cause is not None and not isinstance(cause, ConfigError):
        cause = cause.__cause__
    message = " ".join((str(cause) if cause is not None else getattr(err, "message", str(err))).split())
    message = re.sub(r" \(<class '\w+'>\)", "", message)  # draccus's "'lora' (<class 'str'>)"
    return f"{path}: {message}" if path else message


@functools.cache
def _fields_holding(cls: type, kinds: tuple[Any, ...]) -> frozenset[str]:
    """Fields whose type is one of `kinds` (a type or a generic origin such as tuple), alone or in a union."""
    hints = typing.get_type_hints(cls)
    return frozenset(
        name
        for name, kind in hints.items()
        if {kind, typing.get_origin(kind), *typing.get_args(kind), *map(typing.get_origin, typing.get_args(kind))}
        & set(kinds)
    )


def _mapping_for(cls: type, raw: Any, path: Sequence[str], example: str, text_ok: frozenset[str] = frozenset()) -> dict:
    """`raw` as a mapping for `cls`; text where a list belongs (but for `text_ok` fields) and a bool
    where a number belongs are refused."""
    if not isinstance(raw, dict):
        raise DecodingError(path, f"expected a mapping ({example}), got {raw!r}")
    for name in (_fields_holding(cls, (tuple,)) - text_ok) & raw.keys():
        if isinstance(raw[name], str):
            raise DecodingError((*path, name), f"expected a list, got {raw[name]!r}")
    for name in (_fields_holding(cls, (int, float)) - _fields_holding(cls, (bool,))) & raw.keys():
        if isinstance(raw[name], bool):
            raise DecodingError((*path, name), f"expected a number, got {str(raw[name]).lower()}")
    return raw


def register_strict(cls: type, example: str) -> None:
    """Decode `cls` as draccus does, but refuse a non-mapping and text for its list fields."""

    def decode_strictly(raw: Any, path: Sequence[str] = ()):
        return decode_dataclass(cls, _mapping_for(cls, raw, path, example), path)

    draccus.decode.register(cls, decode_strictly)


for _cls, _example in (
    (Pi05Config, "Pi05Config fields: horizon, morphology, ..."),
    (MorphologyConfig, "MorphologyConfig fields: chunks, topology, ..."),
    (SiglipConfig, "SiglipConfig fields"),
    (GemmaConfig, "GemmaConfig fields"),
):
    register_strict(_cls, _example)


@draccus.decode.register(DatasetSpec)
def _decode_dataset_spec(raw: Any, path: Sequence[str] = ()) -> DatasetSpec:
    """`action_key` is one column name or a list of them (concatenated): kept as text or a tuple."""
    raw = _mapping_for(DatasetSpec, raw, path, "repo_id, embodiment, ...", text_ok=frozenset({"action_key"}))
    keys = raw.get("action_key", "action")
    spec = decode_dataclass(DatasetSpec, {k: v for k, v in raw.items() if k != "action_key"}, path)
    return dataclasses.replace(spec, action_key=tuple(keys) if isinstance(keys, list) else keys)

"""The openpi wire format: msgpack with numpy arrays as tagged maps.

openpi's `openpi_client.msgpack_numpy` encodes an `np.ndarray` as the map
`{b"__ndarray__": True, b"data": raw bytes, b"dtype": dtype.str, b"shape": shape}` and a numpy
scalar as `{b"__npgeneric__": True, b"data": item, b"dtype": dtype.str}`; everything else is
plain msgpack. We speak the same format so openpi clients work unchanged, but decode
defensively: a request comes from the network, so dtypes are restricted to plain numbers and
the byte count must match the shape exactly (openpi's decoder trusts both).
"""

from __future__ import annotations

import math
from typing import Any

import msgpack
import numpy as np

from morphformer.errors import RequestError

# Numeric kinds only: bool, signed/unsigned int, float. Object, void and complex never decode.
_ALLOWED_KINDS = frozenset("biuf")
_MAX_DIMS = 8


def _encode_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind not in _ALLOWED_KINDS:
            raise TypeError(f"cannot send a numpy array of dtype {obj.dtype}")
        return {
            b"__ndarray__": True,
            b"data": np.ascontiguousarray(obj).tobytes(),
            b"dtype": obj.dtype.str,
            b"shape": obj.shape,
        }
    if isinstance(obj, np.generic):
        if obj.dtype.kind not in _ALLOWED_KINDS:
            raise TypeError(f"cannot send a numpy scalar of dtype {obj.dtype}")
        return {b"__npgeneric__": True, b"data": obj.item(), b"dtype": obj.dtype.str}
    raise TypeError(f"cannot send an object of type {type(obj).__name__}")


def _numeric_dtype(tag: Any) -> np.dtype:
    try:
        dtype = np.dtype(tag.decode() if isinstance(tag, bytes) else tag)
    except (TypeError, ValueError, AttributeError) as err:
        raise RequestError(f"array dtype {tag!r} is not a numpy dtype") from err
    if dtype.kind not in _ALLOWED_KINDS:
        raise RequestError(f"array dtype {dtype} is not allowed; send bool, int, uint or float arrays")
    return dtype


def _decode_hook(obj: dict) -> Any:
    if b"__ndarray__" in obj:
        dtype = _numeric_dtype(obj.get(b"dtype"))
        shape, data = obj.get(b"shape"), obj.get(b"data")
        if (
            not isinstance(shape, (list, tuple))
            or len(shape) > _MAX_DIMS
            or not all(isinstance(n, int) and n >= 0 for n in shape)
        ):
            raise RequestError(f"array shape {shape!r} is not a list of at most {_MAX_DIMS} non-negative ints")
        if not isinstance(data, bytes) or len(data) != math.prod(shape) * dtype.itemsize:
            size = len(data) if isinstance(data, bytes) else type(data).__name__
            raise RequestError(
                f"array of shape {tuple(shape)} and dtype {dtype} needs {math.prod(shape) * dtype.itemsize} bytes, got {size}"
            )
        return np.frombuffer(data, dtype=dtype).reshape(shape)
    if b"__npgeneric__" in obj:
        dtype = _numeric_dtype(obj.get(b"dtype"))
        try:
            return dtype.type(obj.get(b"data"))
        except (TypeError, ValueError, OverflowError) as err:
            raise RequestError(f"numpy scalar {obj.get(b'data')!r} does not fit dtype {dtype}") from err
    return obj


def packb(obj: Any) -> bytes:
    """Encode a response (dicts, lists, str, numbers, numpy arrays) in openpi's format."""
    return msgpack.packb(obj, default=_encode_default)


def unpackb(payload: bytes) -> Any:
    """Decode a request; anything that is not valid msgpack-numpy raises `RequestError`."""
    try:
        return msgpack.unpackb(payload, object_hook=_decode_hook)
    except RequestError:
        raise
    except Exception as err:  # msgpack raises several unrelated types for corrupt input
        raise RequestError(
            f"request is not valid msgpack-numpy ({type(err).__name__}{f': {err}' if str(err) else ''})"
        ) from err

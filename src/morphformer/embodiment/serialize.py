"""An Embodiment as plain JSON data, so a checkpoint carries its robots (no description file needed).

`embodiment_to_dict(e)` holds everything the policy uses: the action joints (type, axes in both
frames, limits, links, contact values), `adjacency`, `spd`, the raw `descriptors` (in
`axis_frame`), `cameras`, and the description's path at save time (`source`, for messages only).
`embodiment_from_dict(d)` rebuilds it exactly (JSON floats round-trip) and checks shapes and
types; anything else is an `EmbodimentError`.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from morphformer.embodiment.core import DESCRIPTOR_FEATURES, ContactParams, Embodiment, Joint
from morphformer.errors import EmbodimentError

SERIAL_VERSION = 1


def embodiment_to_dict(embodiment: Embodiment) -> dict[str, Any]:
    return {
        "version": SERIAL_VERSION,
        "name": embodiment.name,
        "joints": [
            {
                **dataclasses.asdict(j),
                "axis": list(j.axis),
                "axis_base": None if j.axis_base is None else list(j.axis_base),
            }
            for j in embodiment.joints
        ],
        "adjacency": embodiment.adjacency.astype(bool).tolist(),
        "spd": embodiment.spd.astype(np.int64).tolist(),
        "descriptors": embodiment.descriptors.astype(np.float64).tolist(),
        "axis_frame": embodiment.axis_frame,
        "cameras": list(embodiment.cameras),
        "source": None if embodiment.source is None else str(embodiment.source),
    }


def _vector(value: Any) -> tuple[float, float, float]:
    if not (isinstance(value, list) and len(value) == 3):
        raise ValueError(f"axis {value!r} is not a 3-vector")
    return tuple(float(v) for v in value)  # type: ignore[return-value]


def embodiment_from_dict(data: Any, where: str = "embodiment") -> Embodiment:
    try:
        if not isinstance(data, dict) or data.get("version") != SERIAL_VERSION:
            raise ValueError(f"not an embodiment record of version {SERIAL_VERSION}")
        joints = []
        for j in data["joints"]:
            contact = ContactParams(**j["contact"])
            axis_base = None if j.get("axis_base") is None else _vector(j["axis_base"])
            joints.append(Joint(**{**j, "axis": _vector(j["axis"]), "axis_base": axis_base, "contact": contact}))
        n = len(joints)
        adjacency = np.asarray(data["adjacency"], dtype=bool)
        spd = np.asarray(data["spd"], dtype=np.int64)
        descriptors = np.asarray(data["descriptors"], dtype=np.float64)
        if (
            n == 0
            or adjacency.shape != (n, n)
            or spd.shape != (n, n)
            or descriptors.shape != (n, len(DESCRIPTOR_FEATURES))
        ):
            raise ValueError(
                f"{n} joints but adjacency {adjacency.shape}, spd {spd.shape}, descriptors {descriptors.shape}"
            )
        if data["axis_frame"] not in ("joint", "base"):
            raise ValueError(f"axis_frame {data['axis_frame']!r}")
        return Embodiment(
            name=str(data["name"]),
            joints=tuple(joints),
            adjacency=adjacency,
            spd=spd,
            descriptors=descriptors,
            source=None if data.get("source") is None else Path(data["source"]),
            cameras=tuple(map(str, data["cameras"])),
            axis_frame=data["axis_frame"],
        )
    except (KeyError, TypeError, ValueError) as err:
        raise EmbodimentError(f"{where}: not a stored embodiment ({type(err).__name__}: {err})") from None


def same_robot(a: Embodiment, b: Embodiment) -> bool:
    """Equal as the policy sees them (everything but the description's path)."""
    x, y = embodiment_to_dict(a), embodiment_to_dict(b)
    x.pop("source"), y.pop("source")
    return x == y

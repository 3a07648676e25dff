"""Kinematic graph of the action joints: contraction, adjacency M_ij and SPD d(i, j)
(docs/design/embodiment.md, "Contraction rule").

Nodes are the action joints. Every other joint (fixed, mimic, passive) is contracted: walking
up from an action joint through non-action joints, the first action joint met is its nearest
action-joint ancestor, and the two are joined by an edge. Action joints that meet no action
joint before reaching the root of their component hang from the same contracted link and are
joined through a virtual root node: 2 hops apart, not adjacent. A floating joint (a free body)
starts its own component; joints in different components are unreachable (SPD_UNREACHABLE).

Example: the two 7-DoF arms of a humanoid on a fixed torso give two chains of 7 whose shoulder
joints are at distance 2 (shoulder - virtual root - shoulder); wrist to wrist is 14.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from morphformer.embodiment.core import SPD_UNREACHABLE
from morphformer.embodiment.description import FLOATING_TYPES, JointSpec
from morphformer.embodiment.errors import KinematicCycleError


def parent_joints(joints: tuple[JointSpec, ...], where: str) -> dict[str, JointSpec]:
    """child link -> the joint whose child it is; refuses anything that is not a forest."""
    parent_of: dict[str, JointSpec] = {}
    for j in joints:
        if j.child in parent_of:
            raise KinematicCycleError(
                f"{where}: link {j.child!r} is the child of two joints ({parent_of[j.child].name!r} and {j.name!r}); "
                "a kinematic loop cannot be an embodiment tree — make one of them the child of a new link"
            )
        parent_of[j.child] = j
    for j in joints:  # every link must reach a root by walking up
        seen = {j.child}
        link = j.parent
        while link in parent_of:
            if link in seen:
                raise KinematicCycleError(
                    f"{where}: the joints form a cycle through link {link!r}; a robot description must be a tree"
                )
            seen.add(link)
            link = parent_of[link].parent
    return parent_of


def contracted_edges(
    joints: tuple[JointSpec, ...], action_joints: list[str], where: str
) -> tuple[list[tuple[int, int]], list[list[int]]]:
    """Edges between action joints (indices into `action_joints`) and the groups of root-level
    action joints that share a virtual root."""
    parent_of = parent_joints(joints, where)
    by_name = {j.name: j for j in joints}
    index = {name: i for i, name in enumerate(action_joints)}
    edges: list[tuple[int, int]] = []
    root_groups: dict[str, list[int]] = {}
    for i, name in enumerate(action_joints):
        link = by_name[name].parent
        while True:
            up = parent_of.get(link)
            if up is None or up.type in FLOATING_TYPES:  # top of this component
                root_groups.setdefault(link, []).append(i)
                break
            if up.name in index:
                edges.append((index[up.name], i))
                break
            link = up.parent
    return edges, [g for g in root_groups.values() if len(g) > 1]


def adjacency_and_spd(
    num: int, edges: list[tuple[int, int]], root_groups: list[list[int]]
) -> tuple[np.ndarray, np.ndarray]:
    """M_ij ([J, J] bool, self included) and d(i, j) ([J, J] int64) by BFS; virtual roots are
    extra nodes J, J+1, ... that count as a hop but are not returned."""
    total = num + len(root_groups)
    neighbours: list[list[int]] = [[] for _ in range(total)]
    for a, b in edges:
        neighbours[a].append(b)
        neighbours[b].append(a)
    for k, group in enumerate(root_groups):
        for i in group:
            neighbours[num + k].append(i)
            neighbours[i].append(num + k)
    spd = np.full((num, num), SPD_UNREACHABLE, dtype=np.int64)
    for source in range(num):
        dist = {source: 0}
        queue = deque([source])
        while queue:
            node = queue.popleft()
            for nxt in neighbours[node]:
                if nxt not in dist:
                    dist[nxt] = dist[node] + 1
                    queue.append(nxt)
        for target, d in dist.items():
            if target < num:
                spd[source, target] = d
    adjacency = np.eye(num, dtype=bool)
    for a, b in edges:
        adjacency[a, b] = adjacency[b, a] = True
    return adjacency, spd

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
    rooted: set[str] = set()  # links known to reach a root: each link is walked up once in all
    for j in joints:
        path, link = [], j.child
        while link in parent_of and link not in rooted:
            if link in path:
                raise KinematicCycleError(
                    f"{where}: the joints form a cycle through link {link!r}; a robot description must be a tree"
                )
            path.append(link)
            link = parent_of[link].parent
        rooted.update(path)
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
    """M_ij ([J, J] bool, self included) and d(i, j) ([J, J] int64) by BFS from each joint
    (scipy's, O(J^2) for a tree); virtual roots are extra nodes J, J+1, ... that count as a hop
    but are not returned."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import shortest_path

    pairs = list(edges) + [(num + k, i) for k, group in enumerate(root_groups) for i in group]
    total = num + len(root_groups)
    rows, cols = (np.asarray([p[side] for p in pairs], dtype=np.int64) for side in (0, 1))
    graph = coo_matrix((np.ones(len(pairs)), (rows, cols)), shape=(total, total)).tocsr()
    hops = shortest_path(graph, directed=False, unweighted=True, indices=np.arange(num))[:, :num]  # BFS in C
    spd = np.where(np.isinf(hops), SPD_UNREACHABLE, hops).astype(np.int64)
    adjacency = np.eye(num, dtype=bool)
    for a, b in edges:
        adjacency[a, b] = adjacency[b, a] = True
    return adjacency, spd

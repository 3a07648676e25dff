"""Graph contraction (docs/design/embodiment.md): nodes = action joints, edges to the nearest action-joint ancestor."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from urdf_helpers import urdf_text

from morphformer.embodiment import SPD_UNREACHABLE, load_embodiment
from morphformer.embodiment.errors import KinematicCycleError
from morphformer.embodiment.graph import adjacency_and_spd, contracted_edges
from morphformer.embodiment.urdf import read_urdf
from morphformer.embodiment.xml import parse_xml


def test_fixed_mimic_and_passive_joints_are_contracted(make_urdf):
    path = make_urdf(
        [
            ("a", "revolute", "base", "l1"),
            ("weld", "fixed", "l1", "l2"),
            ("passive", "revolute", "l2", "l3"),
            ("b", "revolute", "l3", "l4"),
            ("b_mimic", "revolute", "l4", "l5", '<axis xyz="0 0 1"/><limit lower="-1" upper="1"/><mimic joint="b"/>'),
            ("c", "revolute", "l5", "l6"),
        ]
    )
    emb = load_embodiment(path, ["a", "b", "c"])
    np.testing.assert_array_equal(emb.spd, [[0, 1, 2], [1, 0, 1], [2, 1, 0]])


def test_edge_joins_each_joint_to_its_nearest_action_joint_ancestor_in_a_branching_tree(make_urdf):
    # a -> (b -> d, c): a hand with two fingers on one wrist
    path = make_urdf(
        [
            ("a", "revolute", "base", "l1"),
            ("b", "revolute", "l1", "l2"),
            ("c", "revolute", "l1", "l3"),
            ("d", "revolute", "l2", "l4"),
        ]
    )
    emb = load_embodiment(path)
    assert emb.adjacency.astype(int).tolist() == [[1, 1, 1, 0], [1, 1, 0, 1], [1, 0, 1, 0], [0, 1, 0, 1]]
    assert emb.spd[2, 3] == 3  # c - a - b - d


def test_sibling_chains_without_action_ancestor_are_two_hops_apart_via_virtual_root(make_urdf):
    path = make_urdf(
        [
            ("torso_weld", "fixed", "pelvis", "torso"),
            ("left1", "revolute", "torso", "l1"),
            ("left2", "revolute", "l1", "l2"),
            ("right1", "revolute", "torso", "r1"),
            ("right2", "revolute", "r1", "r2"),
            ("head", "revolute", "pelvis", "h"),
        ]
    )
    emb = load_embodiment(path)
    i = {n: k for k, n in enumerate(emb.joint_names)}
    assert not emb.adjacency[i["left1"], i["right1"]]
    assert emb.spd[i["left1"], i["right1"]] == emb.spd[i["left1"], i["head"]] == 2
    assert emb.spd[i["left2"], i["right2"]] == 4


def test_cycle_in_the_urdf_is_an_error(make_urdf):
    loop = make_urdf([("a", "revolute", "l1", "l2"), ("b", "revolute", "l2", "l1")], name="loop")
    with pytest.raises(KinematicCycleError, match="cycle"):
        load_embodiment(loop)
    two_parents = make_urdf(
        [("a", "revolute", "base", "l1"), ("b", "revolute", "l1", "l2"), ("c", "revolute", "base", "l2")],
        name="closed_chain",
    )
    with pytest.raises(KinematicCycleError, match="child of two joints"):
        load_embodiment(two_parents)


def test_unconnected_nodes_get_spd_unreachable():
    _, spd = adjacency_and_spd(3, [(0, 1)], [])
    assert spd[0, 2] == spd[2, 1] == SPD_UNREACHABLE and spd[0, 1] == 1


@st.composite
def random_trees(draw):
    """A random URDF tree: each link's parent is an earlier link; joint types fixed/revolute/prismatic."""
    n = draw(st.integers(2, 14))
    parents = [draw(st.integers(0, i)) for i in range(n)]
    types = draw(st.lists(st.sampled_from(["revolute", "fixed", "prismatic", "continuous"]), min_size=n, max_size=n))
    types[draw(st.integers(0, n - 1))] = "revolute"  # at least one movable joint
    return [(f"j{i}", types[i], f"l{parents[i]}", f"l{i + 1}") for i in range(n)]


@settings(max_examples=60, deadline=None)
@given(random_trees())
def test_spd_of_random_trees_is_a_metric_with_1_exactly_on_edges(tmp_path_factory, joints):
    path = tmp_path_factory.mktemp("tree") / "tree.urdf"
    path.write_text(urdf_text(joints))
    description = read_urdf(parse_xml(path), path)
    action = list(description.default_action_joints)
    edges, groups = contracted_edges(description.joints, action, str(path))
    adjacency, spd = adjacency_and_spd(len(action), edges, groups)
    j = len(action)
    assert (spd == spd.T).all() and (np.diag(spd) == 0).all()
    assert (spd != SPD_UNREACHABLE).all()  # a URDF tree is one component
    edge = adjacency & ~np.eye(j, dtype=bool)
    assert ((spd == 1) == edge).all()
    # axes (i, m, k): d(i, k) <= d(i, m) + d(m, k)
    assert (spd[:, None, :] <= spd[:, :, None] + spd[None, :, :]).all()
    # contracted tree: with a virtual root joining the root-level joints, edges = nodes - 1
    assert len(edges) + sum(len(g) - 1 for g in groups) == j - 1

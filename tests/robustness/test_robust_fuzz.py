"""Structure-aware fuzzing (Hypothesis): every checkpoint file type and every robot-description
element, mutated (a key dropped, a type changed, NaN, inf, a huge value, a wrong shape, a
symlink). Each mutant is either refused with one error line naming the file (CheckpointError /
EmbodimentError; from the CLI exit 2) or works: it loads and gives finite actions / finite robot
numbers. Nothing is ever written. Deterministic (derandomize) and bounded (max_examples)."""

from __future__ import annotations

import contextlib
import io
import json
import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from robust_helpers import TASK, revolute, snapshot, write_urdf
from safetensors.torch import load_file, save_file

from morphformer.cli import main
from morphformer.errors import CheckpointError
from morphformer.policy import load_policy
from morphformer.train import checkpoint as ckpt
from morphformer.train.checkpoint_check import validate_checkpoint
from morphformer.train.state_io import load_state, save_state

FUZZ = settings(
    max_examples=40,  # robot descriptions (cheap); checkpoints take fewer (`CHECKPOINT_FUZZ`)
    deadline=None,
    derandomize=True,
    database=None,
    phases=(Phase.explicit, Phase.generate),  # no shrinking: a failure is reported as drawn, in bounded time
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
CHECKPOINT_FUZZ = settings(FUZZ, max_examples=20)  # each valid mutant also builds the policy and infers
# What a leaf may become: another type, NaN, inf, a huge or negative number, an empty container.
REPLACEMENTS = st.sampled_from(
    [None, True, "abc", "", -1, 0, 10**30, 1e300, float("nan"), float("inf"), -float("inf"), [], {}, [1.0, 2.0]]
)


def _containers(tree: Any, path: tuple = ()) -> list[tuple]:
    """Paths of every dict and list in a JSON-like tree (the root is ())."""
    out = [path] if isinstance(tree, (dict, list)) and tree else []
    items = tree.items() if isinstance(tree, dict) else enumerate(tree) if isinstance(tree, list) else ()
    for key, value in items:
        out += _containers(value, (*path, key))
    return out


def _at(tree: Any, path: tuple) -> Any:
    for key in path:
        tree = tree[key]
    return tree


@st.composite
def json_mutation(draw, tree: Any) -> Any:
    """A copy of `tree` with one entry of one container dropped, replaced or (a list) cut short."""
    tree = json.loads(json.dumps(tree))
    container = _at(tree, draw(st.sampled_from(_containers(tree))))
    key = draw(st.sampled_from(sorted(container, key=str) if isinstance(container, dict) else range(len(container))))
    how = draw(st.sampled_from(["drop", "replace", "replace", "replace"]))
    if how == "drop":
        del container[key]
    else:
        container[key] = draw(REPLACEMENTS)
    return tree


def tensor_mutation(tensor: torch.Tensor, how: str) -> torch.Tensor | None:
    """The tensor NaN, inf or huge everywhere (float32 where it was an integer tensor), of another
    shape or dtype; None: dropped."""
    values = {"nan": float("nan"), "inf": float("inf"), "huge": 3e38}
    if how in values:
        return torch.full(
            tensor.shape, values[how], dtype=tensor.dtype if tensor.is_floating_point() else torch.float32
        )
    if how == "shape":
        return torch.zeros(tensor.numel() + 1, dtype=tensor.dtype)
    if how == "dtype":
        return tensor.to(torch.int32) if tensor.is_floating_point() else tensor.float()
    return None  # "drop"


TENSOR_MUTATIONS = st.sampled_from(["nan", "inf", "huge", "shape", "dtype", "drop"])


@pytest.fixture(scope="module")
def work_step(run, tmp_path_factory) -> Path:
    """A copy of the fixture checkpoint; each example damages one file and restores it."""
    folder = tmp_path_factory.mktemp("fuzz") / "run"
    shutil.copytree(run / "run", folder)
    return ckpt.list_checkpoints(folder)[-1]


@contextlib.contextmanager
def restored(step: Path):
    """The step folder as it was after the block, whatever the block did to it."""
    saved = {p.name: p.read_bytes() for p in step.iterdir() if p.is_file() and not p.is_symlink()}
    try:
        yield
    finally:
        for p in step.iterdir():
            if p.is_symlink() or p.name not in saved:
                p.unlink()
        for name, data in saved.items():
            (step / name).write_bytes(data)


def assert_refused_or_works(step: Path, damaged: str) -> None:
    """Validation either refuses with one line naming the file, or the policy loads and acts finitely;
    nothing in the folder is written either way."""
    before = snapshot(step.parent)
    try:
        valid = validate_checkpoint(step, rank=0)
    except CheckpointError as err:
        message = str(err)
        assert "\n" not in message and str(step) in message, message
        # the file named is the damaged one, or one whose check depends on it (config.json holds the model)
        assert damaged in message or "config.json" in message or "embodiments.json" in message, (damaged, message)
    else:
        policy = load_policy(step)
        (emb,) = valid.embodiments.values()
        obs = {
            "state": np.zeros(emb.num_joints, np.float32),
            "task": TASK,
            "images": {c: np.zeros((16, 16, 3), np.uint8) for c in ("scene", "wrist")},
        }
        assert np.isfinite(policy.infer(obs, seed=0)).all(), damaged
    assert snapshot(step.parent) == before


JSON_FILES = ["config.json", "norm_stats.json", "tokenizer.json", "embodiments.json"]


@CHECKPOINT_FUZZ
@given(data=st.data(), name=st.sampled_from(JSON_FILES))
def test_fuzzed_json_files_are_refused_or_work(work_step, data, name):
    original = json.loads((work_step / name).read_text())
    mutant = data.draw(json_mutation(original))
    with restored(work_step):
        (work_step / name).write_text(json.dumps(mutant))
        assert_refused_or_works(work_step, name)


@settings(CHECKPOINT_FUZZ, max_examples=12)
@given(data=st.data(), name=st.sampled_from(["model.safetensors", "ema.safetensors"]), how=TENSOR_MUTATIONS)
def test_fuzzed_weight_files_are_refused_or_work(work_step, data, name, how):
    tensors = load_file(str(work_step / name))
    key = data.draw(st.sampled_from(sorted(tensors)))
    changed = tensor_mutation(tensors[key], how)
    with restored(work_step):
        rest = {k: v for k, v in tensors.items() if k != key}
        save_file({**rest, **({} if changed is None else {key: changed.contiguous()})}, str(work_step / name))
        assert_refused_or_works(work_step, name)


def _tensor_paths(tree: Any, path: tuple = ()) -> list[tuple]:
    if isinstance(tree, torch.Tensor):
        return [path]
    items = tree.items() if isinstance(tree, dict) else enumerate(tree) if isinstance(tree, list) else ()
    return [p for key, value in items for p in _tensor_paths(value, (*path, key))]


@CHECKPOINT_FUZZ
@given(
    data=st.data(),
    name=st.sampled_from(["training_state.safetensors", "rng_state_0.safetensors"]),
    how=st.sampled_from(["nan", "inf", "huge", "shape", "dtype", "replace", "drop_key"]),
)
def test_fuzzed_training_state_is_refused_or_resumes(work_step, data, name, how):
    tree = load_state(work_step / name)
    if how in ("replace", "drop_key"):
        containers = [p for p in _containers(tree) if isinstance(_at(tree, p), (dict, list))]
        container = _at(tree, data.draw(st.sampled_from(containers)))
        key = data.draw(st.sampled_from(list(container) if isinstance(container, dict) else range(len(container))))
        if how == "drop_key":
            del container[key]
        else:
            container[key] = data.draw(REPLACEMENTS)
    else:
        path = data.draw(st.sampled_from(_tensor_paths(tree)))
        parent = _at(tree, path[:-1])
        changed = tensor_mutation(parent[path[-1]], how)
        parent[path[-1]] = changed if changed is not None else torch.zeros(0)
    with restored(work_step):
        save_state(tree, work_step / name)
        before = snapshot(work_step.parent)
        try:
            valid = validate_checkpoint(work_step, rank=0)
        except CheckpointError as err:
            assert "\n" not in str(err) and str(work_step / name) in str(err), str(err)
        else:  # a valid state must be one the optimiser and the RNGs accept
            from morphformer.train.state_io import set_rng_state

            state = valid.training_state["optimizer"]
            assert all(torch.isfinite(m["exp_avg"]).all() for m in state["state"].values())
            if valid.rng_state is not None:
                set_rng_state(valid.rng_state)
        assert snapshot(work_step.parent) == before


@pytest.mark.parametrize("name", ["model.safetensors", "norm_stats.json", "training_state.safetensors"])
def test_a_symlinked_checkpoint_file_is_refused(work_step, name):
    with restored(work_step):
        target = work_step.parent / f"elsewhere_{name}"
        shutil.copy(work_step / name, target)
        (work_step / name).unlink()
        (work_step / name).symlink_to(target)
        with pytest.raises(CheckpointError, match=f"{name}: is a symlink; a checkpoint holds regular files only"):
            validate_checkpoint(work_step, rank=0)
        target.unlink()


# ---- robot descriptions ------------------------------------------------------------------------


def _base_urdf(path: Path) -> Path:
    """Three joints with every element the loader reads: origin, axis, limit, mimic, contact."""
    contact = '<contact><lateral_friction value="0.8"/><stiffness value="3000"/><damping value="100"/></contact>'
    joints = (
        revolute("j1", "base", "l1", rpy="0 0.2 0")
        + revolute("j2", "l1", "l2", axis="0 1 0")
        + revolute("j3", "l2", "l3").replace("</joint>", '<mimic joint="j2" multiplier="1" offset="0"/></joint>')
    )
    return write_urdf(path, joints, links=("base", "l1", "l2", "l3"), link_xml={"l2": contact})


BASE_MJCF = (
    '<mujoco model="m"><worldbody><body name="b1" pos="0 0 0.1" quat="1 0 0 0">'
    '<joint name="h1" type="hinge" axis="0 0 1" range="-1 1"/><geom size="0.05" friction="1 0.01 0.001"/>'
    '<body name="b2" pos="0 0 0.2"><joint name="s1" type="slide" axis="1 0 0" range="0 0.1"/>'
    '<geom type="box" size="0.02 0.02 0.02"/></body></body></worldbody>'
    '<actuator><position joint="h1"/><position joint="s1"/></actuator></mujoco>'
)
ATTRIBUTE_VALUES = st.sampled_from(["nan", "inf", "-inf", "1e39", "-1e39", "abc", "", "1 2", "0 0 0", "1e-320 0 0"])


@st.composite
def xml_mutation(draw, text: str) -> str:
    """`text` with one element's attribute dropped or changed, or one element dropped or doubled."""
    from lxml import etree

    root = etree.fromstring(text.encode())
    elements = [e for e in root.iter() if e is not root]
    element = draw(st.sampled_from(elements))
    how = draw(st.sampled_from(["attribute", "attribute", "attribute", "drop_attribute", "drop", "double"]))
    if how in ("attribute", "drop_attribute") and element.attrib:
        key = draw(st.sampled_from(sorted(element.attrib)))
        if how == "drop_attribute":
            del element.attrib[key]
        else:
            element.set(key, draw(ATTRIBUTE_VALUES))
    elif how == "double":
        element.addnext(etree.fromstring(etree.tostring(element)))
    else:
        element.getparent().remove(element)
    return etree.tostring(root).decode()


def assert_show_is_one_line_or_finite(path: Path) -> None:
    """`embodiment show --json`: exit 0 with finite numbers, or exit 2 with one `error:` line naming the file."""
    before = snapshot(path.parent)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["embodiment", "show", str(path), "--json"])
    if code == 0:
        summary = json.loads(out.getvalue())
        numbers = [
            *np.ravel(summary["descriptors"]),
            *(v for j in summary["joint_details"] for v in (j["lower"], j["upper"], *j["axis"])),
        ]
        assert all(math.isfinite(v) for v in numbers), summary
    else:
        lines = err.getvalue().strip().splitlines()
        assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), (code, err.getvalue())
        assert "Traceback" not in err.getvalue()
    assert snapshot(path.parent) == before


@pytest.fixture(scope="module")
def description_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz_descriptions")


@FUZZ
@given(data=st.data())
def test_fuzzed_urdf_elements_are_refused_or_load(description_dir, data):
    base = _base_urdf(description_dir / "base.urdf").read_text()
    path = description_dir / "r.urdf"
    path.write_text(data.draw(xml_mutation(base)))
    assert_show_is_one_line_or_finite(path)


@FUZZ
@given(data=st.data())
def test_fuzzed_mjcf_elements_are_refused_or_load(description_dir, data):
    path = description_dir / "m.xml"
    path.write_text(data.draw(xml_mutation(BASE_MJCF)))
    assert_show_is_one_line_or_finite(path)

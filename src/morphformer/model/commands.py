"""`morphformer model summary|mask`: parameter counts (built on the meta device) and mask pictures.

The masks themselves are built in `model/masks.py`; drawing them is this command's business."""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
from pathlib import Path
from typing import TYPE_CHECKING

from morphformer.model.configuration import MORPHOLOGY_VARIANTS, PRESETS, Pi05Config, TopologyKind, get_config

if TYPE_CHECKING:
    from torch import Tensor

    from morphformer.embodiment.core import Embodiment

TOPOLOGY_KINDS: tuple[str, ...] = TopologyKind.__args__


def add_arguments(parser: argparse.ArgumentParser) -> None:
    commands = parser.add_subparsers(dest="command", required=True)
    summary = commands.add_parser("summary", help="parameter counts of a preset x variant (no weights allocated)")
    mask = commands.add_parser("mask", help="picture of the full attention mask for an embodiment")
    for sub in (summary, mask):
        sub.add_argument(
            "--preset", default="pi05" if sub is summary else "tiny", help=f"model size: {', '.join(PRESETS)}"
        )
        sub.add_argument("--variant", default="baseline", help=f"morphology variant: {', '.join(MORPHOLOGY_VARIANTS)}")
    summary.add_argument("--json", action="store_true", help="print one JSON object")
    mask.add_argument("--embodiment", required=True, help="built-in embodiment name or a .urdf/.xml path")
    mask.add_argument(
        "--mask",
        choices=TOPOLOGY_KINDS,
        default=None,
        help="topology kind of the KT->KT block (turns kinematic tokens on; default: the variant's)",
    )
    mask.add_argument("--plot", type=Path, required=True, help="output image (PNG, PDF, SVG)")


def build_config(args: argparse.Namespace) -> Pi05Config:
    config = get_config(args.preset, args.variant)
    if getattr(args, "mask", None) is not None:
        morphology = config.morphology
        init = "hard" if args.mask == "soft" and morphology.topology_init == "zero" else morphology.topology_init
        morphology = dataclasses.replace(morphology, kinematic_tokens=True, topology=args.mask, topology_init=init)
        config = config.replace(morphology=morphology)
    return config


def parameter_summary(config: Pi05Config) -> dict:
    """Counts of the model built on the meta device. VLM = SigLIP + projector + Gemma (embedding
    and norms included); action = expert (adaRMS dense and final norm included) + action_in/out_proj
    + time_mlp_in/out (the AP-FT trainable set, paper appendix); morphology per sub-module."""
    import torch

    from morphformer.model.pi05 import Pi05Policy

    with torch.device("meta"):
        model = Pi05Policy(config)

    def count(*names: str) -> int:
        return sum(p.numel() for name in names for p in getattr(model, name).parameters())

    morphology = (
        {}
        if model.morphology is None
        else {name: sum(p.numel() for p in module.parameters()) for name, module in model.morphology.named_children()}
    )
    vlm = count("vision", "projector", "vlm")
    action = count("expert", "action_in_proj", "action_out_proj", "time_mlp_in", "time_mlp_out")
    return {
        "vlm_params": vlm,
        "vision_params": count("vision", "projector"),
        "action_params": action,
        "morphology_params": morphology,
        "total_params": vlm + action + sum(morphology.values()),
    }


def plot_attention_mask(config: Pi05Config, embodiment: Embodiment, path: str | Path) -> None:
    """The paper's appendix figure for `config` and `embodiment`, written to `path` (PNG, PDF, ...).

    Top row: the whole mask (images, prompt, actions, kinematic tokens) of each distinct layer type;
    bottom row: its joint-to-joint block at joint level (bias values; blocked pairs white).
    The prefix is one image per camera of the embodiment (at least one) and a full-length prompt.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    import torch

    from morphformer.embodiment.core import EmbodimentBatch
    from morphformer.model.masks import attention_masks
    from morphformer.model.morphology import Morphology
    from morphformer.model.topology import blocked_value

    num_images = max(1, len(embodiment.cameras))
    num_prefix = num_images * config.image_tokens + config.max_token_len
    emb = EmbodimentBatch.from_embodiments([embodiment])
    morph_config = config.morphology
    groups = [("image", num_images * config.image_tokens), ("prompt", config.max_token_len), ("action", config.horizon)]
    if morph_config.enabled:
        with torch.no_grad():
            morphology = Morphology(
                morph_config, config.horizon, config.expert.width, config.expert.depth, config.expert.num_heads
            )
            kt_valid = morphology.token_valid(emb)
            biases = morphology.layer_biases(emb, torch.float32)
        groups.append(("kinematic", kt_valid.shape[1]))
    else:
        morphology, kt_valid, biases = None, None, [None] * config.expert.depth
    masks = attention_masks(
        torch.ones(1, num_prefix, dtype=torch.bool),
        num_actions=config.horizon,
        kt_valid=kt_valid,
        kt_biases=biases,
        kt_attend_actions=morph_config.kt_attend_actions,
        queries="all",
        dtype=torch.float32,
    )

    layer_types: list[tuple[list[int], Tensor]] = []  # (layers, mask) with identical masks grouped
    for layer, mask in enumerate(masks):
        for layers, seen in layer_types:
            if seen is mask or torch.equal(seen, mask):
                layers.append(layer)
                break
        else:
            layer_types.append(([layer], mask))

    blocked = blocked_value(torch.float32)
    columns = len(layer_types)
    rows = 2 if morphology is not None else 1
    fig, axes = plt.subplots(rows, columns, figsize=(4.2 * columns, 4.2 * rows), squeeze=False)
    edges = np.cumsum([0] + [n for _, n in groups])
    for column, (layers, mask) in enumerate(layer_types):
        open_keys = (mask[0] > blocked / 2).any(dim=0).numpy()  # [Q, K]: open for some head
        ax = axes[0, column]
        ax.imshow(open_keys, cmap="Greys", vmin=0, vmax=1.4, interpolation="nearest")
        ax.set_title(f"{config.morphology.topology}: {describe_layers(layers)}", fontsize=9)
        centres = (edges[:-1] + edges[1:]) / 2 - 0.5
        ax.set_xticks(centres, [name for name, _ in groups], fontsize=7, rotation=45)
        ax.set_yticks(centres, [name for name, _ in groups], fontsize=7)
        for edge in edges[1:-1]:
            ax.axhline(edge - 0.5, color="tab:red", linewidth=0.5)
            ax.axvline(edge - 0.5, color="tab:red", linewidth=0.5)
        if morphology is None:
            continue
        tokens_per_joint = morphology.tokens_per_joint
        joint_block = mask[0, 0, -kt_valid.shape[1] :: tokens_per_joint, -kt_valid.shape[1] :: tokens_per_joint]
        values = np.where(joint_block.numpy() <= blocked / 2, np.nan, joint_block.numpy())
        ax = axes[1, column]
        low = min(-3.0, float(np.nanmin(values)))
        image = ax.imshow(values, cmap="viridis", vmin=low, vmax=0, interpolation="nearest")
        names = embodiment.joint_names
        ax.set_xticks(range(len(names)), names, rotation=90, fontsize=6)
        ax.set_yticks(range(len(names)), names, fontsize=6)
        ax.set_title("joint-to-joint block (head 0): bias; white = blocked", fontsize=8)
        fig.colorbar(image, ax=ax, fraction=0.046)
    fig.suptitle(f"attention mask, {embodiment.name}, {len(masks)} layers (dark = attends)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def describe_layers(layers: list[int]) -> str:
    """[0, 2, 4] -> "layers 0, 2, ..., 4" style labels that stay short for 18 layers."""
    if len(layers) == 1:
        return f"layer {layers[0]}"
    steps = {b - a for a, b in itertools.pairwise(layers)}
    if len(layers) > 3 and len(steps) == 1:
        step = steps.pop()
        return (
            f"layers {layers[0]}-{layers[-1]}" if step == 1 else f"layers {layers[0]}, {layers[1]}, ..., {layers[-1]}"
        )
    return "layers " + ", ".join(map(str, layers))


def run(args: argparse.Namespace) -> int:
    config = build_config(args)
    if args.command == "mask":
        from morphformer.embodiment import load_embodiment

        plot_attention_mask(config, load_embodiment(args.embodiment), args.plot)
        print(f"wrote {args.plot}")
        return 0
    summary = {"preset": args.preset, "variant": args.variant, **parameter_summary(config)}
    if args.json:
        print(json.dumps(summary))
    else:
        for key, value in summary.items():
            print(f"{key:>18}: {value:,}" if isinstance(value, int) else f"{key:>18}: {value}")
    return 0

"""`morphformer embodiment show NAME_OR_PATH [--action-joints a,b,c] [--json] [--plot OUT.png]` and
`morphformer embodiment generate --seed S [--dof 4-7] --out DIR` (DIR/robot.urdf, a generated arm)."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from morphformer.embodiment.core import DESCRIPTOR_FEATURES, SPD_UNREACHABLE, Embodiment
from morphformer.embodiment.loader import BUILTIN_EMBODIMENTS, load_embodiment
from morphformer.errors import ConfigError

MAX_PRINTED_MATRIX = 64  # joints up to which `show` prints the adjacency and SPD matrices as text


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="subcommand", required=True, metavar="show | generate")
    generate = sub.add_parser("generate", help="write DIR/robot.urdf: a generated serial arm with a parallel gripper")
    generate.add_argument("--seed", type=int, required=True, help="the arm's seed: one seed, one arm")
    generate.add_argument("--dof", type=int, help="arm joints, 4-7 (default: drawn from the seed)")
    generate.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for robot.urdf")
    show = sub.add_parser("show", help="joint table, adjacency and SPD matrices of one embodiment")
    show.add_argument(
        "embodiment",
        metavar="NAME_OR_PATH",
        help=f"built-in ({', '.join(BUILTIN_EMBODIMENTS)}) or a .urdf / MJCF .xml file",
    )
    show.add_argument("--action-joints", help="comma-separated joint names, in action order (default: see docs)")
    show.add_argument(
        "--axis-frame",
        choices=("joint", "base"),
        default="joint",
        help="frame of the descriptors' axes: joint (as written, the paper's; default) or base (robot base frame at q=0)",
    )
    show.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    show.add_argument(
        "--plot",
        type=Path,
        metavar="OUT.png",
        help="also save the kinematic graph beside the Full-Mask and SPD matrices",
    )


def run(args: argparse.Namespace) -> int:
    if args.subcommand == "generate":
        return _generate(args)
    action_joints = None
    if args.action_joints is not None:
        action_joints = [n.strip() for n in args.action_joints.split(",") if n.strip()]
    emb = load_embodiment(args.embodiment, action_joints, axis_frame=args.axis_frame)
    if args.plot is not None:
        plot_embodiment(emb, args.plot)
    if args.json:
        print(json.dumps(embodiment_summary(emb)))
    else:
        print_embodiment(emb)
        if args.plot is not None:
            print(f"plot: {args.plot}")
    return 0


def _generate(args: argparse.Namespace) -> int:
    from morphformer.embodiment.generate import generate_arm

    arm = generate_arm(args.seed, args.dof)
    if args.out.exists() and not args.out.is_dir():
        raise ConfigError(f"--out {args.out}: exists and is not a directory")
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "robot.urdf"
    partial = path.with_suffix(".urdf.partial")
    partial.write_text(arm.urdf)
    partial.replace(path)  # never a half-written robot.urdf
    print(f"{path}: {arm.name}, {arm.dof} DoF ({arm.family}), reach {arm.reach:.2f} m")
    return 0


def embodiment_summary(emb: Embodiment) -> dict:
    """Everything `show --json` prints: name, joints, adjacency, spd, descriptors (+ details)."""
    return {
        "name": emb.name,
        "source": str(emb.source) if emb.source else None,
        "joints": emb.joint_names,
        "adjacency": emb.adjacency.astype(int).tolist(),
        "spd": emb.spd.tolist(),
        "spd_unreachable": SPD_UNREACHABLE,
        "descriptor_features": list(DESCRIPTOR_FEATURES),
        "axis_frame": emb.axis_frame,
        "descriptors": emb.descriptors.tolist(),
        "joint_details": [
            {
                "name": j.name,
                "type": j.type,
                "axis": list(j.axis),
                "axis_base": None if j.axis_base is None else list(j.axis_base),
                "lower": j.lower,
                "upper": j.upper,
                "parent_link": j.parent_link,
                "child_link": j.child_link,
                "contact": dataclasses.asdict(j.contact),
            }
            for j in emb.joints
        ],
        "cameras": list(emb.cameras),
    }


def print_embodiment(emb: Embodiment) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console(width=None if sys.stdout.isatty() else 200)  # pipes: wide enough for the whole table
    table = Table(title=f"{emb.name}: {emb.num_joints} action joints ({emb.source})")
    for column in (
        "#",
        "joint",
        "type",
        "axis",
        "lower",
        "upper",
        "lateral",
        "spinning",
        "stiffness",
        "damping",
        "anchor",
        "contact from",
    ):
        table.add_column(column, justify="left" if column in ("joint", "type", "contact from") else "right")
    for i, j in enumerate(emb.joints):
        c = j.contact
        table.add_row(
            str(i),
            j.name,
            j.type,
            " ".join(f"{a:+.3g}" for a in j.axis),
            f"{j.lower:.4f}",
            f"{j.upper:.4f}",
            f"{c.lateral_friction:g}",
            f"{c.spinning_friction:g}",
            f"{c.stiffness:g}",
            f"{c.damping:g}",
            "yes" if c.friction_anchor else "no",
            c.source,
        )
    console.print(table)
    if emb.num_joints > MAX_PRINTED_MATRIX:  # a J x J text matrix of a long chain is megabytes nobody reads
        console.print(f"adjacency and shortest-path distances: {emb.num_joints} x {emb.num_joints}, in `--json`")
        return
    console.print("adjacency M_ij (1 = self or edge):")
    console.print(_matrix_text(emb.adjacency.astype(int)), highlight=False)
    console.print(f"shortest-path distance d(i, j) ({SPD_UNREACHABLE} = unreachable):")
    console.print(_matrix_text(emb.spd), highlight=False)


def _matrix_text(matrix: np.ndarray) -> str:
    width = max(2, max(len(str(v)) for v in matrix.flat) + 1)
    header = "    " + "".join(f"{i:>{width}}" for i in range(matrix.shape[1]))
    rows = [f"{i:>3} " + "".join(f"{v:>{width}}" for v in row) for i, row in enumerate(matrix.tolist())]
    return "\n".join([header, *rows])


def draw_graph(emb: Embodiment, ax) -> None:
    """The kinematic graph (nodes = action joints, numbered) on a matplotlib axis, axes off."""
    import networkx as nx

    graph = nx.Graph()
    graph.add_nodes_from(range(emb.num_joints))
    graph.add_edges_from((i, k) for i, k in zip(*np.nonzero(np.triu(emb.adjacency, 1)), strict=True))
    reachable = emb.spd != SPD_UNREACHABLE
    far = int(emb.spd.max()) + 2
    dist = {
        i: {k: (int(emb.spd[i, k]) if reachable[i, k] else far) for k in range(emb.num_joints)}
        for i in range(emb.num_joints)
    }
    pos = nx.kamada_kawai_layout(graph, dist=dist)
    # pairs at distance 2 without a common neighbour are joined through a virtual root
    common = emb.adjacency.astype(int) @ emb.adjacency.astype(int)
    for i, k in zip(*np.nonzero(np.triu((emb.spd == 2) & (common == 0), 1)), strict=True):
        (x0, y0), (x1, y1) = pos[i], pos[k]
        ax.plot([x0, x1], [y0, y1], ls="--", color="grey", lw=1)
        ax.plot((x0 + x1) / 2, (y0 + y1) / 2, marker="s", color="grey", ms=5)
    nx.draw_networkx(
        graph,
        pos=pos,
        ax=ax,
        node_color="#8fb8de",
        node_size=520,
        font_size=9,
        labels={i: str(i) for i in range(emb.num_joints)},
    )
    ax.axis("off")


def plot_embodiment(emb: Embodiment, out: Path) -> None:
    """Kinematic graph (nodes = action joints) | Full-Mask (0 on edges/self, -inf elsewhere) | SPD."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not out.parent.exists():
        raise ConfigError(f"--plot {out}: folder {out.parent} does not exist; create it or pick another path")
    fig, (ax_graph, ax_mask, ax_spd) = plt.subplots(1, 3, figsize=(16, 5.2))
    draw_graph(emb, ax_graph)
    ax_graph.set_title(f"{emb.name}: kinematic graph (dashed: via virtual root)")
    ax_graph.text(
        0.0,
        -0.02,
        "\n".join(f"{i}: {n}" for i, n in enumerate(emb.joint_names)),
        transform=ax_graph.transAxes,
        fontsize=7,
        va="top",
        family="monospace",
    )
    ax_mask.imshow(emb.adjacency, cmap="Greys", vmin=0, vmax=1)
    ax_mask.set_title("Full-Mask: attend (black) where i = j or (i, j) is an edge")
    spd = np.where(emb.spd == SPD_UNREACHABLE, np.nan, emb.spd.astype(float))
    image = ax_spd.imshow(spd, cmap="viridis")
    for (i, k), v in np.ndenumerate(emb.spd):
        ax_spd.text(k, i, "∞" if v == SPD_UNREACHABLE else str(v), ha="center", va="center", fontsize=7, color="w")
    ax_spd.set_title("shortest-path distance d(i, j)")
    fig.colorbar(image, ax=ax_spd, fraction=0.046)
    for ax in (ax_mask, ax_spd):
        ax.set_xlabel("key joint j")
        ax.set_ylabel("query joint i")
    fig.tight_layout()
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)

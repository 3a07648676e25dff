"""Pick-and-place tasks: graspable primitives, open containers, instructions, per-seed layouts.

A `Task` names what to move (`obj`) and where (`container`), plus distractor objects and
containers so that the instruction, not the scene, decides what to do. `sample_layout(task, rng)`
turns a seeded generator into a `Layout` (poses, distractor choice, colour and size jitter); the
scene builder (`scene.py`) turns a layout into MuJoCo bodies. Lengths in metres, table top at z=0.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from morphformer.embodiment.generate import GENERATED_PREFIX
from morphformer.errors import SimError

Rgba = tuple[float, float, float, float]


@dataclass(frozen=True)
class ObjectKind:
    """A graspable primitive. `size` is MuJoCo's: box half-extents, (radius, half-length) of a
    cylinder or capsule, (radius,) of a sphere. `lying` puts a cylinder/capsule axis horizontal."""

    name: str
    shape: str  # "box" | "cylinder" | "capsule" | "sphere" | "ellipsoid" (semi-axes)
    size: tuple[float, ...]
    rgba: Rgba
    mass: float
    lying: bool = False
    friction: float = 1.0  # sliding friction coefficient (MuJoCo takes the larger of two geoms')

    def half_height(self, scale: float = 1.0) -> float:
        if self.shape in ("box", "ellipsoid"):
            return self.size[2] * scale
        if self.shape == "sphere" or self.lying:
            return self.size[0] * scale
        return (self.size[1] + (self.size[0] if self.shape == "capsule" else 0.0)) * scale

    def footprint(self, scale: float = 1.0) -> float:
        """Radius of the object's footprint on the table (for non-overlapping placement)."""
        if self.shape == "box":
            return float(np.hypot(self.size[0], self.size[1])) * scale
        if self.shape == "ellipsoid":
            return max(self.size[:2]) * scale
        if self.lying:
            return (self.size[1] + self.size[0]) * scale
        return self.size[0] * scale


@dataclass(frozen=True)
class ContainerKind:
    """An open container built from boxes: a floor and walls (a polygon ring when `round`).

    inner: inner radius (round) or inner half-extents (x, y) (square).
    region_height: height of the target region above the floor's top (the target AABB of
        docs/design/sim.md, "Success").
    """

    name: str
    round: bool
    inner: tuple[float, ...]
    wall_height: float
    rgba: Rgba
    wall_thickness: float = 0.008
    floor_thickness: float = 0.008
    region_height: float | None = None  # default: up to the rim

    def inner_half_extents(self, scale: float = 1.0) -> tuple[float, float]:
        if self.round:
            return (self.inner[0] * scale, self.inner[0] * scale)
        return (self.inner[0] * scale, self.inner[1] * scale)

    def footprint(self, scale: float = 1.0) -> float:
        hx, hy = self.inner_half_extents(scale)
        return float(np.hypot(hx, hy)) + self.wall_thickness if not self.round else hx + self.wall_thickness

    def region(self, centre: np.ndarray, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """World AABB (lo, hi) of the target region: the largest axis-aligned box inside the cavity
        (for a round container, the square inscribed in its inner circle)."""
        hx, hy = self.inner_half_extents(scale)
        if self.round:
            hx = hy = hx / np.sqrt(2.0)
        top = self.region_height if self.region_height is not None else self.wall_height
        lo = np.array([centre[0] - hx, centre[1] - hy, self.floor_thickness])
        hi = np.array([centre[0] + hx, centre[1] + hy, self.floor_thickness + top])
        return lo, hi


@dataclass(frozen=True)
class Task:
    """One embodiment/task pair: instruction, object, target container, distractors, limits.

    workspace: ((x_lo, x_hi), (y_lo, y_hi)) of the table where things are placed (world frame).
    obj_yaw: (lo, hi) rad of the object's yaw. Boxes and lying capsules have a few grasp yaws; a
        range narrower than their symmetry period (centred on the rig's `grasp_yaw`) lets the
        expert grasp at a yaw that is a continuous function of the object's, so that nearby scenes
        get nearby demonstrations. Distractors turn freely.
    """

    embodiment: str
    name: str
    instruction: str
    obj: ObjectKind
    container: ContainerKind
    workspace: tuple[tuple[float, float], tuple[float, float]]
    distractor_objects: tuple[ObjectKind, ...] = ()
    distractor_containers: tuple[ContainerKind, ...] = ()
    num_distractors: tuple[int, int] = (1, 2)  # min, max distractor objects per episode
    p_distractor_container: float = 0.5
    time_limit: float = 15.0  # seconds of simulated time
    max_separation: float = np.inf  # m between object and container (one arm must reach both)
    min_separation: float = 0.0  # m between object and container centres (a flung object rarely
    # lands in a container far away)
    min_gap: float = 0.02  # m between footprints (room for the fingers)
    reach: float = np.inf  # m from the robot's base (the world origin) within which things are placed
    obj_yaw: tuple[float, float] = (-np.pi, np.pi)
    obj_region: tuple[tuple[float, float], tuple[float, float]] | None = None  # (x, y) ranges of the centre
    container_region: tuple[tuple[float, float], tuple[float, float]] | None = None


@dataclass(frozen=True)
class Placed:
    """One object or container in an episode: kind, table position (x, y), yaw, jitter."""

    kind: ObjectKind | ContainerKind
    xy: tuple[float, float]
    yaw: float
    scale: float
    rgba: Rgba


@dataclass(frozen=True)
class Layout:
    obj: Placed
    container: Placed
    distractors: tuple[Placed, ...]
    distractor_containers: tuple[Placed, ...]


def _jitter_rgba(rgba: Rgba, rng: np.random.Generator, amount: float = 0.06) -> Rgba:
    rgb = np.clip(np.asarray(rgba[:3]) + rng.uniform(-amount, amount, 3), 0.0, 1.0)
    return (*map(float, rgb), rgba[3])


def sample_layout(task: Task, rng: np.random.Generator, max_tries: int = 200) -> Layout:
    """Seeded scene: container and object poses without overlaps, distractor choice, jitter."""
    taken: list[tuple[float, float, float]] = []  # (x, y, radius)

    def place(
        kind: ObjectKind | ContainerKind,
        size_jitter: float,
        required: bool = True,
        near: tuple[float, float] | None = None,
        yaw_range: tuple[float, float] = (-np.pi, np.pi),
        region: tuple[tuple[float, float], tuple[float, float]] | None = None,
    ) -> Placed | None:
        (x_lo, x_hi), (y_lo, y_hi) = task.workspace
        scale = float(rng.uniform(1.0 - size_jitter, 1.0 + size_jitter))
        radius = kind.footprint(scale)
        # Stay on the workspace by the axis-aligned extent (containers do not turn), keep apart by radius.
        if isinstance(kind, ContainerKind):
            ex, ey = (h + kind.wall_thickness for h in kind.inner_half_extents(scale))
        else:
            ex = ey = radius
        (x_lo, x_hi), (y_lo, y_hi) = (x_lo + ex, x_hi - ex), (y_lo + ey, y_hi - ey)  # where its centre may lie
        if region is not None:  # the task's smaller range for this thing's centre
            (x_lo, x_hi), (y_lo, y_hi) = (
                (max(x_lo, region[0][0]), min(x_hi, region[0][1])),
                (max(y_lo, region[1][0]), min(y_hi, region[1][1])),
            )
        if x_hi < x_lo or y_hi < y_lo:
            raise SimError(f"task {task.embodiment}/{task.name}: {kind.name!r} does not fit in the workspace")
        for _ in range(max_tries):
            x = float(rng.uniform(x_lo, x_hi))
            y = float(rng.uniform(y_lo, y_hi))
            if (
                near is not None
                and not task.min_separation <= np.hypot(x - near[0], y - near[1]) <= task.max_separation
            ):
                continue
            if np.hypot(x, y) > task.reach:
                continue
            if all(np.hypot(x - tx, y - ty) > radius + tr + task.min_gap for tx, ty, tr in taken):
                taken.append((x, y, radius))
                # Square containers stay axis-aligned so that their target AABB is exact.
                yaw = 0.0 if isinstance(kind, ContainerKind) else float(rng.uniform(*yaw_range))
                return Placed(kind, (x, y), yaw, scale, _jitter_rgba(kind.rgba, rng))
        if not required:  # a crowded table goes without this distractor
            return None
        raise SimError(f"task {task.embodiment}/{task.name}: could not place {kind.name!r} in the workspace")

    container = place(task.container, 0.05, region=task.container_region)
    obj = place(task.obj, 0.08, near=container.xy, yaw_range=task.obj_yaw, region=task.obj_region)
    extra_containers: list[Placed] = []
    if task.distractor_containers and rng.uniform() < task.p_distractor_container:
        kind = task.distractor_containers[rng.integers(len(task.distractor_containers))]
        extra_containers.append(place(kind, 0.05, required=False))
    lo, hi = task.num_distractors
    count = min(int(rng.integers(lo, hi + 1)), len(task.distractor_objects))
    chosen = rng.choice(len(task.distractor_objects), size=count, replace=False) if count else []
    distractors = [place(task.distractor_objects[i], 0.08, required=False) for i in chosen]
    return Layout(obj, container, tuple(p for p in distractors if p), tuple(p for p in extra_containers if p))


# --- the objects and containers of the built-in tasks -------------------------------------------------
RED, GREEN, BLUE, YELLOW = (
    (0.85, 0.12, 0.1, 1.0),
    (0.2, 0.7, 0.25, 1.0),
    (0.15, 0.3, 0.85, 1.0),
    (0.95, 0.85, 0.15, 1.0),
)

CUBE = ObjectKind("cube", "box", (0.025, 0.025, 0.025), RED, 0.08)
CAN = ObjectKind("can", "cylinder", (0.027, 0.045), (0.55, 0.6, 0.7, 1.0), 0.1)
BANANA = ObjectKind("banana", "capsule", (0.018, 0.05), YELLOW, 0.08, lying=True)
BALL = ObjectKind("ball", "sphere", (0.03,), GREEN, 0.06)
# Fruit is slightly flattened: it rests where it is put instead of rolling off like a ball.
ORANGE = ObjectKind("orange", "ellipsoid", (0.019, 0.019, 0.017), (1.0, 0.5, 0.05, 1.0), 0.04, friction=1.5)
LIME = ObjectKind("lime", "ellipsoid", (0.017, 0.017, 0.015), GREEN, 0.04, friction=1.5)
SMALL_BLOCK = ObjectKind("blue block", "box", (0.015, 0.015, 0.015), BLUE, 0.03)
RED_BLOCK = ObjectKind("red block", "box", (0.022, 0.022, 0.022), RED, 0.06)
BLUE_BLOCK = ObjectKind("blue block", "box", (0.022, 0.022, 0.022), BLUE, 0.06)
GREEN_BLOCK = ObjectKind("green block", "box", (0.022, 0.022, 0.022), GREEN, 0.06)

BOWL = ContainerKind("bowl", True, (0.075,), 0.045, (0.6, 0.78, 0.92, 1.0))
MUG = ContainerKind("mug", True, (0.05,), 0.075, (0.92, 0.92, 0.88, 1.0))
BIN = ContainerKind("bin", False, (0.1, 0.08), 0.06, (0.35, 0.35, 0.42, 1.0))
PLATE = ContainerKind("plate", True, (0.06,), 0.012, (0.95, 0.95, 0.95, 1.0), region_height=0.06)
# 6.5 cm walls (5 cm before): a block that flailing arms fling across the table hits them more often
# than it lands inside (random policy 5 -> 2 of 600); 8 cm cost the expert, its tilted hand, 4 %
YELLOW_BOX = ContainerKind("yellow box", False, (0.065, 0.065), 0.065, YELLOW)
BLUE_BOX = ContainerKind("blue box", False, (0.065, 0.065), 0.065, BLUE)

_PANDA_WORKSPACE = ((0.3, 0.72), (-0.32, 0.32))
_PANDA_OBJECTS = (CUBE, CAN, BANANA, BALL)
_PANDA_CONTAINERS = (BOWL, MUG, BIN)


# Object yaws within +-45 deg of the grasp the rig's hand makes without turning its wrist (the Panda's
# and G1's fingers close along world y at home): a cube is grasped across the faces nearest that
# direction, a lying banana (its axis along its body y) across its axis; both then turn with the object.
_BOX_YAW = (-np.pi / 4, np.pi / 4)
_LYING_YAW = (-3 * np.pi / 4, -np.pi / 4)  # the banana points away from the robot, +-45 deg


# The object starts in a 20 x 20 cm square on the robot's right, its container in one on its left
# (LIBERO-style placement regions). Over the whole table, a learner given the exact object poses
# imitated cube_in_bowl in 27 % of held-out scenes from 150 demonstrations; with these regions, 80 %
# (docs/design/learning.md). Distractors still use the whole table.
_PANDA_OBJ_REGION = ((0.42, 0.62), (-0.25, -0.05))
_PANDA_CONTAINER_REGION = ((0.42, 0.62), (0.05, 0.25))


def _panda_task(
    name: str,
    instruction: str,
    obj: ObjectKind,
    container: ContainerKind,
    obj_yaw: tuple[float, float] = (-np.pi, np.pi),
    gap: float = 0.0,
) -> Task:
    """gap: m by which a large container's and its object's regions are pulled apart from y = 0."""
    (ox, (oy_lo, oy_hi)), (cx, (cy_lo, cy_hi)) = _PANDA_OBJ_REGION, _PANDA_CONTAINER_REGION
    return Task(
        "panda",
        name,
        instruction,
        obj,
        container,
        _PANDA_WORKSPACE,
        obj_yaw=obj_yaw,
        obj_region=(ox, (oy_lo, oy_hi - gap)),
        container_region=(cx, (cy_lo + gap, cy_hi)),
        distractor_objects=tuple(o for o in _PANDA_OBJECTS if o is not obj),
        distractor_containers=tuple(c for c in _PANDA_CONTAINERS if c is not container),
    )


# The base corpus (`sim_base`, docs/design/study.md "The paper's protocol"): four tasks per robot
# that no study trains or evaluates on, with new objects, containers, placements and prompts, so that
# fine-tuning on a study's target task starts from a model that has never seen that task.
SMALL_BOWL = ContainerKind("small bowl", True, (0.055,), 0.03, (0.55, 0.8, 0.6, 1.0))
PLUM = ObjectKind("plum", "ellipsoid", (0.018, 0.018, 0.016), (0.45, 0.15, 0.5, 1.0), 0.04, friction=1.5)
GREEN_BOX = ContainerKind("green box", False, (0.065, 0.065), 0.065, GREEN)


def _mirrored(task: Task) -> Task:
    """`task` with its object's and container's placement regions swapped across y = 0."""
    (ox, (oy_lo, oy_hi)), (cx, (cy_lo, cy_hi)) = task.obj_region, task.container_region
    return replace(task, obj_region=(ox, (-oy_hi, -oy_lo)), container_region=(cx, (-cy_hi, -cy_lo)))


_TARGET_TASKS = (
    _panda_task("cube_in_bowl", "put the cube in the bowl", CUBE, BOWL, _BOX_YAW),
    _panda_task("can_in_mug", "put the can in the mug", CAN, MUG),
    _panda_task("banana_in_bin", "put the banana in the bin", BANANA, BIN, _LYING_YAW, gap=0.03),
    # The SO-101's table corners lie past 34 cm, where its 5-DoF arm no longer gets the jaws deep
    # enough around the fruit (its remaining expert failures were all there). The fruit starts
    # 18 cm or more from the plate: flung by random flailing from nearer, it landed there in ~1 %.
    # Placement regions as the Panda's (fruit on the right, plate on the left): the quickstart's
    # baseline went from 36 % to 68 % on this task with them (docs/design/learning.md).
    Task(
        "so101",
        "orange_on_plate",
        "grab the orange and place it into the plate",
        ORANGE,
        PLATE,
        workspace=((0.12, 0.34), (-0.2, 0.2)),
        reach=0.34,
        min_separation=0.18,
        distractor_objects=(LIME, SMALL_BLOCK),
        obj_region=((0.16, 0.28), (-0.18, -0.06)),
        container_region=((0.19, 0.27), (0.05, 0.135)),
        num_distractors=(1, 1),
        p_distractor_container=0.0,
    ),
    # The G1 carries with one arm, so block and box lie within 25 cm of each other and 38 cm of
    # its base (further, its expert failed on reach: carries that could not lower into the box).
    # Placement regions (block on its right, box near the middle) were tried and not kept: the
    # exact-pose probe imitated 7/30 instead of 3/30, but random flailing succeeded 6/600, not 2/600.
    Task(
        "g1_dex1",
        "red_block_in_yellow_box",
        "pick up the red block and place it inside the yellow box",
        RED_BLOCK,
        YELLOW_BOX,
        workspace=((0.22, 0.38), (-0.26, 0.26)),
        max_separation=0.25,
        min_gap=0.05,
        obj_yaw=_BOX_YAW,
        distractor_objects=(BLUE_BLOCK, GREEN_BLOCK),
        distractor_containers=(BLUE_BOX,),
    ),
)


def _variant(task: Task, name: str, instruction: str, obj: ObjectKind, container: ContainerKind, **changes) -> Task:
    """A base-corpus task on `task`'s robot and table: another object, container and prompt."""
    return replace(task, name=name, instruction=instruction, obj=obj, container=container, **changes)


_TARGET = {(t.embodiment, t.name): t for t in _TARGET_TASKS}
_SO101, _G1 = _TARGET[("so101", "orange_on_plate")], _TARGET[("g1_dex1", "red_block_in_yellow_box")]
BASE_TASKS = (
    _panda_task("ball_in_bin", "put the ball in the bin", BALL, BIN, gap=0.03),
    _panda_task("lime_in_bowl", "place the lime in the bowl", LIME, BOWL),
    _panda_task("block_in_box", "put the blue block into the blue box", BLUE_BLOCK, BLUE_BOX, _BOX_YAW),
    _mirrored(_panda_task("orange_in_small_bowl", "move the orange to the small bowl", ORANGE, SMALL_BOWL)),
    _variant(
        _SO101,
        "lime_on_plate",
        "grab the lime and place it on the plate",
        LIME,
        PLATE,
        distractor_objects=(ORANGE, SMALL_BLOCK),
    ),
    _variant(
        _SO101,
        "plum_on_plate",
        "put the plum on the plate",
        PLUM,
        PLATE,
        distractor_objects=(ORANGE, LIME),
    ),
    _mirrored(_variant(_SO101, "orange_in_small_bowl", "put the orange in the small bowl", ORANGE, SMALL_BOWL)),
    _mirrored(
        _variant(
            _SO101,
            "lime_in_small_bowl",
            "drop the lime into the small bowl",
            LIME,
            SMALL_BOWL,
            distractor_objects=(ORANGE, SMALL_BLOCK),
        )
    ),
    _variant(
        _G1,
        "blue_block_in_blue_box",
        "pick up the blue block and place it inside the blue box",
        BLUE_BLOCK,
        BLUE_BOX,
        distractor_objects=(RED_BLOCK, GREEN_BLOCK),
        distractor_containers=(YELLOW_BOX,),
    ),
    _variant(
        _G1,
        "green_block_in_yellow_box",
        "put the green block in the yellow box",
        GREEN_BLOCK,
        YELLOW_BOX,
        distractor_objects=(RED_BLOCK, BLUE_BLOCK),
    ),
    _variant(
        _G1,
        "red_block_in_green_box",
        "move the red block into the green box",
        RED_BLOCK,
        GREEN_BOX,
        distractor_objects=(BLUE_BLOCK, GREEN_BLOCK),
        distractor_containers=(YELLOW_BOX,),
    ),
    _variant(
        _G1,
        "blue_block_in_yellow_box",
        "place the blue block inside the yellow box",
        BLUE_BLOCK,
        YELLOW_BOX,
        distractor_objects=(RED_BLOCK, GREEN_BLOCK),
        distractor_containers=(GREEN_BOX,),
    ),
)
TASKS: dict[tuple[str, str], Task] = {(t.embodiment, t.name): t for t in (*_TARGET_TASKS, *BASE_TASKS)}


# --- the arms whose rig is derived from their description (sim/derive.py; issue 31) --------------------
# The UR5e and the iiwa do the Panda's tasks in the Panda's scenes (workspace, placement regions,
# distractors): the same tasks on other bodies. Every generated arm (`morphformer embodiment
# generate`, robot names "generated_s{seed}_d{dof}") does GENERATED_TASKS: the can is round, so an
# arm of any DoF can grasp it from above.
TASKS.update(
    {
        (embodiment, name): replace(TASKS[("panda", name)], embodiment=embodiment)
        for embodiment in ("ur5e", "iiwa")
        for name in ("cube_in_bowl", "can_in_mug")
    }
)
GENERATED_TASKS: dict[str, Task] = {"can_in_mug": replace(TASKS[("panda", "can_in_mug")], embodiment=GENERATED_PREFIX)}


def get_task(embodiment: str, task: str) -> Task:
    """The task of a built-in robot (`TASKS`), or of a generated arm (`GENERATED_TASKS`, by its name's prefix)."""
    if embodiment.startswith(GENERATED_PREFIX + "_"):
        if task not in GENERATED_TASKS:
            raise SimError(f"generated arms have no task {task!r}; choose from {', '.join(GENERATED_TASKS)}")
        return GENERATED_TASKS[task]
    if (embodiment, task) not in TASKS:
        pairs = ", ".join(f"{e}/{t}" for e, t in TASKS)
        raise SimError(f"unknown embodiment/task {embodiment}/{task}; choose from {pairs} (`morphformer sim list`)")
    return TASKS[(embodiment, task)]

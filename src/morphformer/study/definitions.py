"""The paper's tables as data: each study is a list of conditions (a training preset plus overrides),
one budget, and the orderings the paper claims (docs/design/study.md).

A condition trains on its preset's datasets (optionally a subset of its tasks) and is evaluated on
exactly the tasks it trained on. Every condition of a study shares the study's budget, training
seeds and evaluation settings, so rows differ only in what the condition names.

| study             | rows | seeds | what it reruns                                              |
|-------------------|-----:|------:|-------------------------------------------------------------|
| droid_variants    | 7    | 2     | DROID table: baseline, KT, +Full, +Mix, +Soft, +FiLM, +Mix+FiLM |
| multi_embodiment  | 6    | 2     | Panda-SO101 curves: 8:2 mixture, and each robot alone       |
| g1_variants       | 6    | 1     | G1 Dex1 table                                               |
| chunks            | 5    | 1     | G in {1, 2, 4, 8, 16}, KT + Mix + FiLM                      |
| akt               | 4    | 1     | M in {0, 1, 2, 4} auxiliary kinematic tokens, KT + Mix      |
| bias_init         | 5    | 1     | Soft-Mask init zero / hard / mix / linear, and KT + Mix     |
| encoders          | 4    | 1     | linear vs lin_swiglu_lin KT encoder, KT and KT + Mix        |
| film_axis_frame   | 2    | 1     | FiLM axes in joint vs base frame, on the mixture (not in the paper) |
| env_state_input   | 2    | 2     | the state track's object poses as a token vs prompt bins, baseline (not in the paper) |
| unseen_base       | 2    | 3     | sim_base trained on with 16 generated arms added, pi0.5 and KT + Mix + FiLM (issue 31) |
| unseen_robot      | 16   | 3     | ur5e, iiwa, 8 generated arms: zero-shot and 10/25/50 demos, from the base or scratch |
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

from morphformer.errors import StudyError

Operator = Literal[">", ">=", "<", "<="]
OPERATORS = (">", ">=", "<", "<=")
AVG = "Avg"  # a claim's metric: SR pooled over all the condition's tasks (else an embodiment's name)


@dataclass(frozen=True)
class Claim:
    """An ordering the paper states: `left op right` on `metric` (condition names of the study).

    `metric` is "Avg" (SR pooled over each condition's tasks) or an embodiment (pooled over its
    tasks). `statement` is the paper's wording the claim comes from; one statement may need several
    claims ("Soft < hard masks" is Soft < Full and Soft < Mix)."""

    left: str
    op: Operator
    right: str
    statement: str
    metric: str = AVG

    def __post_init__(self) -> None:
        if self.op not in OPERATORS:
            raise StudyError(
                f"claim {self.left} {self.op} {self.right}: the operator must be one of {', '.join(OPERATORS)}"
            )
        if self.left == self.right:
            raise StudyError(f"claim {self.left} {self.op} {self.right} compares a condition with itself")

    def __str__(self) -> str:
        where = "" if self.metric == AVG else f" ({self.metric})"
        return f"{self.left} {self.op} {self.right}{where}"


@dataclass(frozen=True)
class Comparison:
    """A difference the study measures that the paper does not claim: `left` against `right` on
    `metric`, reported as higher, lower, no difference as large as the study's margin, or not
    resolved (verdicts.py).
    `question` says what the difference means, e.g. "transfer if higher, interference if lower"."""

    left: str
    right: str
    question: str
    metric: str = AVG

    def __str__(self) -> str:
        return str(self.as_claim())

    def as_claim(self) -> Claim:
        """`left > right`: judged by the same rule as a claim, then worded as a difference."""
        return Claim(self.left, ">", self.right, self.question, self.metric)


@dataclass(frozen=True)
class Condition:
    """One row: `preset` (train/presets.py `<protocol>/<variant>`) with `overrides` (as
    `morphformer train` takes them, e.g. `--model.morphology.chunks=4`), trained on the preset's
    datasets of `train_tasks` (task ids; () = all of them) and evaluated on those tasks.

    In a study with a `base`, the row fine-tunes from the base study's condition `base_condition`
    (None: the base's reference) at base seed `seed % base.seeds`, or trains from scratch
    (`from_scratch`). `demos` is how many of the budget's demonstrations per task it trains on, drawn
    by the training seed (None: the budget's `subset`); 0 trains nothing and evaluates the base's
    checkpoint as it is (zero-shot; the robots it never saw are normalised by their demonstrations'
    statistics, docs/design/study.md "The unseen-robot study")."""

    name: str  # results folder and claim key
    preset: str
    label: str  # table row
    overrides: tuple[str, ...] = ()
    train_tasks: tuple[str, ...] = ()
    paper_sr: float | None = None  # the paper's number for this row (the study's `paper_metric`), %
    base_condition: str | None = None
    from_scratch: bool = False
    demos: int | None = None

    def __post_init__(self) -> None:
        if self.demos is not None and self.demos < 0:
            raise StudyError(f"condition {self.name}: demos must be >= 0, got {self.demos}")
        if self.from_scratch and (self.demos == 0 or self.base_condition is not None):
            raise StudyError(f"condition {self.name}: from_scratch names no base condition and trains (demos >= 1)")

    @property
    def evaluate_only(self) -> bool:
        """Zero demonstrations: the base's checkpoint evaluated untrained."""
        return self.demos == 0


@dataclass(frozen=True)
class Budget:
    """What each condition gets, per training seed. `calibrated` is set once the numbers were chosen
    on the baseline alone (its SR within 30-70 %) on the frozen regime (docs/design/study.md,
    "Budget and calibration"); until then `study run` refuses the study without --allow-uncalibrated."""

    demos: int  # successful expert demonstrations per task
    train_steps: int
    trials: int  # evaluation trials per task at the final step (paper: 300)
    curve_points: int = 1  # evaluated checkpoints, evenly spaced; the last is the final step
    curve_trials: int = 0  # trials per task at each earlier point
    calibrated: bool = False
    note: str = ""  # how the numbers were chosen
    # Each training seed trains on this seeded share of every task's `demos` (the paper's DROID 1/8);
    # seed k draws the same share for every condition, so one seed index is one paired comparison.
    subset: float = 1.0

    def __post_init__(self) -> None:
        for name in ("demos", "train_steps", "trials", "curve_points"):
            if getattr(self, name) < 1:
                raise StudyError(f"budget {name} must be >= 1, got {getattr(self, name)}")
        if not 0 < self.subset <= 1 or round(self.demos * self.subset) < 1:
            raise StudyError(f"budget subset must be in (0, 1] and keep >= 1 of {self.demos} demos, got {self.subset}")
        if self.train_steps % self.curve_points:
            raise StudyError(
                f"budget: train_steps {self.train_steps} is not a multiple of curve_points {self.curve_points}"
            )
        if self.curve_points > 1 and self.curve_trials < 1:
            raise StudyError(f"budget: {self.curve_points} curve points need curve_trials >= 1")

    def curve_steps(self) -> tuple[int, ...]:
        """Training steps evaluated, ascending; the last is `train_steps`."""
        return tuple(self.train_steps * k // self.curve_points for k in range(1, self.curve_points + 1))


@dataclass(frozen=True)
class Evaluation:
    """How trials run (evaluate/rollout.py). Trials run in blocks of `block` consecutive seeds, each
    block on `num_envs` envs with its own sampling seed, so a block's results do not depend on which
    process runs it or on what ran before: the unit of resuming (docs/design/study.md)."""

    replan_steps: int = 8
    num_envs: int = 10
    block: int = 20
    max_steps: int | None = None  # None: the task's time limit

    def __post_init__(self) -> None:
        for name in ("replan_steps", "num_envs", "block"):
            if getattr(self, name) < 1:
                raise StudyError(f"evaluation {name} must be >= 1, got {getattr(self, name)}")


@dataclass(frozen=True)
class Study:
    name: str
    title: str  # the paper's table or figure this reruns
    conditions: tuple[Condition, ...]
    budget: Budget
    claims: tuple[Claim, ...] = ()
    comparisons: tuple[Comparison, ...] = ()  # measured beyond the paper's claims
    seeds: int = 1  # training seeds 0 .. seeds-1
    overrides: tuple[str, ...] = ()  # for every condition, before its own
    evaluation: Evaluation = Evaluation()
    paper_metric: str = AVG  # what the conditions' paper_sr are: "Avg" or "Macro"
    # The paper's protocol: every condition fine-tunes from a final checkpoint of this study (its
    # condition `Condition.base_condition`, seed k % its seeds; e.g. `sim_base`), which `study run`
    # builds first where missing; a `from_scratch` condition does not.
    base: str | None = None
    equivalence_margin: float = 5.0  # δ of the verdicts (study/verdicts.py), points of SR

    def __post_init__(self) -> None:
        names = [c.name for c in self.conditions]
        if not names:
            raise StudyError(f"study {self.name}: no conditions")
        if len(set(names)) != len(names):
            raise StudyError(f"study {self.name}: condition names repeat ({', '.join(names)})")
        for what, pairs in (("claim", self.claims), ("comparison", self.comparisons)):
            for pair in pairs:
                for side in (pair.left, pair.right):
                    if side not in names:
                        raise StudyError(
                            f"study {self.name}: {what} {pair} names {side!r}, not one of its conditions ({', '.join(names)})"
                        )
        if self.seeds < 1:
            raise StudyError(f"study {self.name}: seeds must be >= 1, got {self.seeds}")
        if self.base == self.name:
            raise StudyError(f"study {self.name}: a study cannot fine-tune from itself")
        for c in self.conditions:
            if self.base is None and (c.from_scratch or c.base_condition is not None or c.evaluate_only):
                raise StudyError(
                    f"study {self.name}, condition {c.name}: base_condition, from_scratch and demos=0 need a study `base`"
                )
            if c.demos is not None and c.demos > self.budget.demos:
                raise StudyError(
                    f"study {self.name}, condition {c.name}: demos {c.demos} > the budget's {self.budget.demos} per task"
                )
        if not 0 < self.equivalence_margin < 100:
            raise StudyError(
                f"study {self.name}: equivalence_margin must be in (0, 100) points, got {self.equivalence_margin}"
            )

    @property
    def reference(self) -> Condition:
        """The condition the budget is calibrated on, alone: the first (the baseline where there is one)."""
        return self.conditions[0]

    def condition(self, name: str) -> Condition:
        return next(c for c in self.conditions if c.name == name)


# A study whose budget is not chosen yet gets the sim presets' own numbers and the paper's trial
# count; its budget is then set on its reference condition alone and marked calibrated
# (docs/design/study.md, "Budget and calibration"). Every study below is calibrated.
_PLACEHOLDER = "placeholder (the quickstart's 6000 steps, 100 demos per task): not chosen on the baseline yet"
PLACEHOLDER = Budget(demos=100, train_steps=6000, trials=300, note=_PLACEHOLDER)


def _variants(protocol: str, rows: tuple[tuple[str, str, float | None], ...], **fields) -> tuple[Condition, ...]:
    """One condition per (variant, label, paper SR) of `protocol`."""
    return tuple(
        Condition(variant, f"{protocol}/{variant}", label, paper_sr=paper, **fields) for variant, label, paper in rows
    )


def _best(best: str, others: tuple[str, ...], statement: str) -> tuple[Claim, ...]:
    return tuple(Claim(best, ">", other, statement) for other in others)


_DROID_ROWS = (
    ("baseline", "pi0.5", 19.7),
    ("kt", "KT", 36.0),
    ("kt_full", "KT + Full-Mask", 30.1),
    ("kt_mix", "KT + Mix-Mask", 36.9),
    ("kt_soft", "KT + Soft-Mask", 26.1),
    ("kt_film", "KT + FiLM", 37.7),
    ("kt_mix_film", "KT + Mix-Mask + FiLM", 47.4),
)
DROID_VARIANTS = Study(
    name="droid_variants",
    title="Single-embodiment results on DROID (paper Table: KT, masks, FiLM)",
    conditions=_variants("sim_panda", _DROID_ROWS),
    budget=Budget(
        demos=100,
        train_steps=4500,
        trials=300,
        calibrated=True,
        note="Chosen on the baseline alone (seed 0, 300 trials per task, 100 demos): Avg 20.6 % at 3000 steps, "
        "53.2 % at 4500, 69.7 % at 6000 (2026-12-17/18).",
    ),
    seeds=2,
    claims=(
        Claim("kt", ">", "baseline", "KT > baseline"),
        Claim("kt_mix", ">=", "kt", "Mix >= none > Full"),
        Claim("kt", ">", "kt_full", "Mix >= none > Full"),
        Claim("kt_soft", "<", "kt_full", "Soft < hard masks"),
        Claim("kt_soft", "<", "kt_mix", "Soft < hard masks"),
        Claim("kt_film", ">", "kt", "FiLM adds"),
        Claim("kt_mix_film", ">", "kt_mix", "FiLM adds"),
        *_best("kt_mix_film", ("baseline", "kt", "kt_full", "kt_soft", "kt_film"), "KT + Mix + FiLM best"),
    ),
)

# The 8:2 mixture, and each robot alone at the same budget (demos per task, steps): transfer or
# interference shows as the mixture's per-robot SR against the single-robot run's.
MULTI_EMBODIMENT = Study(
    name="multi_embodiment",
    title="Multi-embodiment learning curves on Panda-SO101 (paper Figure: Macro SR vs steps)",
    conditions=(
        Condition("mix_baseline", "sim_panda_so101/baseline", "pi0.5, Panda:SO-101 8:2", paper_sr=13.75),
        Condition("mix_kt_mix_film", "sim_panda_so101/kt_mix_film", "KT + Mix + FiLM, Panda:SO-101 8:2", paper_sr=21.0),
        Condition("panda_baseline", "sim_panda/baseline", "pi0.5, Panda alone"),
        Condition("panda_kt_mix_film", "sim_panda/kt_mix_film", "KT + Mix + FiLM, Panda alone"),
        Condition(
            "so101_baseline", "sim_panda_so101/baseline", "pi0.5, SO-101 alone", train_tasks=("orange_on_plate",)
        ),
        Condition(
            "so101_kt_mix_film",
            "sim_panda_so101/kt_mix_film",
            "KT + Mix + FiLM, SO-101 alone",
            train_tasks=("orange_on_plate",),
        ),
    ),
    budget=Budget(
        demos=100,
        train_steps=6000,
        trials=300,
        curve_points=4,
        curve_trials=100,
        calibrated=True,
        note="Chosen on the baseline alone (mix_baseline seed 0, 2026-12-18): Macro 59.1 % at 6000 steps "
        "(Panda 41.0 / 59.3 / 68.3 %, SO-101 62.0 %, 300 trials per task), rising from 0 % at 1500 steps.",
    ),
    seeds=2,
    paper_metric="Macro",
    # The main text claims Macro SR, "ours above pi0.5 throughout training"; Macro has no Wilson
    # interval, so the claims are the appendix's per robot: better on DROID, comparable on SO101.
    claims=(
        Claim(
            "mix_kt_mix_film", ">", "mix_baseline", "improves performance on DROID throughout training", metric="panda"
        ),
        Claim("mix_kt_mix_film", ">=", "mix_baseline", "comparable performance on SO101", metric="so101"),
    ),
    comparisons=tuple(
        Comparison(f"mix_{variant}", f"{robot}_{variant}", "transfer if higher, interference if lower", robot)
        for variant in ("baseline", "kt_mix_film")
        for robot in ("panda", "so101")
    ),
)


_G1_ROWS = (
    ("baseline", "pi0.5", 24.7),
    ("kt", "KT", 24.3),
    ("kt_full", "KT + Full-Mask", 23.8),
    ("kt_mix", "KT + Mix-Mask", 27.3),
    ("kt_film", "KT + FiLM", 25.3),
    ("kt_mix_film", "KT + Mix-Mask + FiLM", 28.0),
)
G1_VARIANTS = Study(
    name="g1_variants",
    title="Single-embodiment results on Unitree G1 Dex1 (16-DoF bimanual)",
    conditions=_variants("sim_g1", _G1_ROWS),
    budget=Budget(
        demos=100,
        train_steps=9000,
        trials=300,
        curve_points=3,
        curve_trials=100,
        calibrated=True,
        note="Chosen on the baseline alone (baseline seed 0, 2026-12-18): 46.7 % at 9000 steps (300 trials), "
        "rising from 9.0 % at 3000 and 37.0 % at 6000 steps (100 trials each).",
    ),
    claims=(
        *_best("kt_mix_film", ("baseline", "kt", "kt_full", "kt_mix", "kt_film"), "KT + Mix + FiLM best"),
        Claim("kt_mix", ">", "kt", "Mix-Mask improves on KT"),
    ),
)


# The ablations change one field of a row of droid_variants (sim_panda) or multi_embodiment
# (sim_panda_so101), so they take that study's budget, chosen on its pi0.5 baseline alone; a budget
# calibrated on an ablation's own reference row would be chosen on a variant. `same_row` says which
# of the ablation's rows trains exactly a row of the headline study and what that scored there
# (inside 30-70 %, so gains and losses have room). No curve: the paper's ablations are tables.
def _headline_budget(study: Study, same_row: str) -> Budget:
    return replace(
        study.budget,
        curve_points=1,
        curve_trials=0,
        note=f"{study.name}'s budget, chosen on its baseline alone; {same_row} in {study.name} ({study.seeds} seeds).",
    )


# G is swept with KT + Mix + FiLM; the paper's chunk table is KT alone (its G=1 row is the KT row),
# so the paper's numbers are not this table's and are left out.
CHUNKS = Study(
    name="chunks",
    title="Effect of the temporal chunk size G (KT + Mix-Mask + FiLM)",
    conditions=tuple(
        Condition(f"g{g}", "sim_panda/kt_mix_film", f"G = {g}", overrides=(f"--model.morphology.chunks={g}",))
        for g in (1, 2, 4, 8, 16)
    ),
    budget=_headline_budget(DROID_VARIANTS, "G = 1 is its KT + Mix-Mask + FiLM row, 56.2 % Avg"),
    claims=_best("g1", ("g2", "g4", "g8", "g16"), "G = 1 best; larger chunks reduce SR"),
)

# The paper's AKT table adds M auxiliary tokens under each mask; its largest gain is under Mix-Mask
# (37.0 -> 47.3), so the M sweep runs on KT + Mix.
AKT = Study(
    name="akt",
    title="Effect of auxiliary kinematic tokens M (KT + Mix-Mask)",
    conditions=tuple(
        Condition(
            f"m{m}", "sim_panda/kt_mix", f"M = {m}", overrides=(f"--model.morphology.aux_tokens={m}",), paper_sr=paper
        )
        for m, paper in ((0, 37.0), (1, 47.3), (2, None), (4, None))
    ),
    budget=_headline_budget(DROID_VARIANTS, "M = 0 is its KT + Mix-Mask row, 54.0 % Avg"),
    claims=(Claim("m1", ">", "m0", "AKT improves SR, especially with Mix-Mask"),),
)

# kt_mix is a reference row: the paper's claim that every Soft-Mask init stays below the hard masks.
BIAS_INIT = Study(
    name="bias_init",
    title="Effect of the Soft-Mask bias initialisation",
    conditions=(
        *(
            Condition(
                f"soft_{init}",
                "sim_panda/kt_soft",
                f"Soft-Mask, {init} init",
                overrides=(f"--model.morphology.topology_init={init}",),
                paper_sr=paper,
            )
            for init, paper in (("zero", 26.1), ("hard", 25.1), ("mix", 28.1), ("linear", 20.4))
        ),
        Condition("kt_mix", "sim_panda/kt_mix", "KT + Mix-Mask", paper_sr=36.9),
    ),
    budget=_headline_budget(DROID_VARIANTS, "the hard init is its KT + Soft-Mask row, 53.3 % Avg"),
    claims=(
        *_best("soft_mix", ("soft_zero", "soft_hard", "soft_linear"), "Mix init best among Soft-Mask inits"),
        *(
            Claim(f"soft_{init}", "<", "kt_mix", "every Soft-Mask init below Mix-Mask")
            for init in ("zero", "hard", "mix", "linear")
        ),
    ),
)

ENCODERS = Study(
    name="encoders",
    title="Kinematic-token encoder: linear vs lin_swiglu_lin (paper appendix)",
    conditions=tuple(
        Condition(
            f"{base}_{encoder}",
            f"sim_panda/{base}",
            f"{label}, {encoder}",
            overrides=(f"--model.morphology.encoder={encoder}",),
            paper_sr=paper,
        )
        for base, label, encoder, paper in (
            ("kt", "KT", "linear", 26.7),
            ("kt", "KT", "lin_swiglu_lin", 36.0),
            ("kt_mix", "KT + Mix-Mask", "linear", 27.7),
            ("kt_mix", "KT + Mix-Mask", "lin_swiglu_lin", 36.9),
        )
    ),
    budget=_headline_budget(DROID_VARIANTS, "KT, linear is its KT row, 56.7 % Avg"),
    claims=(
        Claim("kt_lin_swiglu_lin", ">", "kt_linear", "lin_swiglu_lin above linear"),
        Claim("kt_mix_lin_swiglu_lin", ">", "kt_mix_linear", "lin_swiglu_lin above linear"),
    ),
)

# Beyond the paper: no claimed ordering, the table is the result.
FILM_AXIS_FRAME = Study(
    name="film_axis_frame",
    title="FiLM descriptors with joint-frame vs base-frame axes, Panda:SO-101 8:2 (not in the paper)",
    conditions=tuple(
        Condition(
            f"axes_{frame}",
            "sim_panda_so101/kt_mix_film",
            f"KT + Mix + FiLM, {frame}-frame axes",
            overrides=(f"--model.morphology.axis_frame={frame}",),
        )
        for frame in ("joint", "base")
    ),
    budget=_headline_budget(
        MULTI_EMBODIMENT, "the joint frame is its KT + Mix + FiLM, Panda:SO-101 8:2 row, 53.2 % Macro"
    ),
)

# The benchmark's own question (issue: "measure both and pick the one that learns"), on the baseline
# alone: the object and target poses as one continuous prefix token (the regime) or discretised
# into the prompt as pi0.5 writes the state. Two seeds, as the headline tables, since it is a regime
# choice.
ENV_STATE_INPUT = Study(
    name="env_state_input",
    title="The environment state as a continuous token vs prompt bins, pi0.5 baseline, Panda:SO-101 8:2 "
    "(not in the paper)",
    conditions=(
        Condition("token", "sim_panda_so101/baseline", "pi0.5, poses as a continuous token"),
        Condition(
            "prompt",
            "sim_panda_so101/baseline",
            "pi0.5, poses as prompt bins",
            overrides=("--model.env_state_dim=0", "--model.env_state_in_prompt=true"),
        ),
    ),
    budget=_headline_budget(MULTI_EMBODIMENT, "the token is its pi0.5, Panda:SO-101 8:2 row, 56.6 % Macro"),
    seeds=2,
    comparisons=tuple(
        Comparison("prompt", "token", "prompt bins read the poses better if higher, the token if lower", metric)
        for metric in (AVG, "panda", "so101")
    ),
)

# ---- the paper's protocol: a pretrained base, then fine-tuning on a data subset -------------------
# The base (the paper's pi05-base) is a study of its own, one condition and seed: Full-FT of the
# baseline on the base corpus (sim/tasks.py BASE_TASKS, four tasks per robot that no study trains or
# evaluates on). Every condition of a `base=` study starts from its final checkpoint.
SIM_BASE = Study(
    name="sim_base",
    title="The benchmark's pi05-base: Full-FT on the base corpus (4 tasks per robot that no study uses)",
    conditions=(Condition("base", "sim_base", "pi0.5 base, Full-FT"),),
    budget=Budget(
        demos=150,
        train_steps=160_000,
        trials=100,
        curve_points=8,
        curve_trials=30,
        calibrated=True,
        note="A base is trained to its plateau (its learning curve shows whether it got there), not into the "
        "30-70 % band; 150 demonstrations per task, more than any study's 100.",
    ),
)

# The paper's rows as the paper ran them: its KT rows use the lin_swiglu_lin encoder (appendix
# table: KT 36.0, KT + Mix 36.9, KT + Mix + FiLM 47.1), its main Soft-Mask row the zero init. Every
# KT row reads its tokens through the zero-init gate (`kt_gate`), so at step 0 each variant samples
# exactly the base's actions. Beyond the paper: KT + Mix with the kinematic tokens blind to the action
# tokens (`kt_attend_actions=false`), where the joint-to-joint mask can bind.
_PAPER_KT = ("--model.morphology.encoder=lin_swiglu_lin", "--model.morphology.kt_gate=true")
_BLIND = ("--model.morphology.kt_attend_actions=false",)


def _paper_rows(protocol: str, rows: tuple[tuple[str, str, float | None], ...]) -> tuple[Condition, ...]:
    """`_variants` with the paper's encoder and the gate on every KT row, Soft-Mask at zero init."""
    return tuple(
        replace(
            c,
            label=c.label if c.name == "baseline" else f"{c.label} (lin_swiglu_lin)",
            overrides=()
            if c.name == "baseline"
            else (*_PAPER_KT, *(("--model.morphology.topology_init=zero",) if c.name == "kt_soft" else ())),
        )
        for c in _variants(protocol, rows)
    )


def _blind_rows(protocol: str) -> tuple[Condition, ...]:
    return tuple(
        Condition(
            f"{variant}_blind",
            f"{protocol}/{variant}",
            f"{label} (lin_swiglu_lin), KT blind to actions",
            overrides=(*_PAPER_KT, *_BLIND),
        )
        for variant, label in (("kt_mix", "KT + Mix-Mask"), ("kt_mix_film", "KT + Mix-Mask + FiLM"))
    )


_BLIND_COMPARISONS = tuple(
    Comparison(f"{variant}_blind", variant, "the mask binds once the tokens cannot read the actions, if higher")
    for variant in ("kt_mix", "kt_mix_film")
)
# Until each is chosen on its baseline alone from the baseline's learning curve (the last two points
# within noise: its plateau), the paper-protocol studies run only with --allow-uncalibrated.
_PROTOCOL_PLACEHOLDER = Budget(
    demos=200,
    subset=0.125,
    train_steps=16_000,
    trials=300,
    curve_points=4,
    curve_trials=100,
    note="placeholder: 200 demos per task, each seed's 1/8 (25), 16000 steps (curve at 4k-16k, where a plateau can "
    "show: the AP-FT baseline still rose at 8000 on the 80k base); not chosen on the baseline yet",
)
DROID_VARIANTS_APFT = Study(
    name="droid_variants_apft",
    title="Single-embodiment results on DROID under the paper's protocol (pretrained base, AP-FT, 1/8 of the data)",
    conditions=(*_paper_rows("sim_panda", _DROID_ROWS), *_blind_rows("sim_panda")),
    budget=replace(
        _PROTOCOL_PLACEHOLDER,
        calibrated=True,
        note="Chosen on the baseline alone (3 seeds, AP-FT from the 160k sim_base, 2026-12-23/24; calibration.json): "
        "Avg 69.0 / 75.3 / 75.4 / 79.5 % at 4k / 8k / 12k / 16k, at its plateau (12k -> 16k on the same 900 scenes "
        "75.4 -> 78.1 %, McNemar p = 0.062; every task p >= 0.30), below the 85 % ceiling; between-seed SD 0.7 "
        "points, the trials' own 1.3 used instead: 3 seeds for a 7-point MDE",
    ),
    seeds=3,
    overrides=("--finetune=apft",),
    base="sim_base",
    claims=DROID_VARIANTS.claims,
    comparisons=_BLIND_COMPARISONS,
)
MULTI_EMBODIMENT_APFT = Study(
    name="multi_embodiment_apft",
    title="Multi-embodiment results on Panda-SO101 under the paper's protocol (pretrained base, AP-FT, 1/8 of the data)",
    conditions=tuple(
        replace(c, overrides=_PAPER_KT, label=f"{c.label} (lin_swiglu_lin)") if "kt" in c.name else c
        for c in MULTI_EMBODIMENT.conditions
    ),
    budget=replace(
        _PROTOCOL_PLACEHOLDER,
        calibrated=True,
        note="Chosen on the baseline alone (mix_baseline, 3 seeds, AP-FT from the 160k sim_base, 2026-12-24; "
        "calibration.json): Macro 66.5 / 73.9 / 77.9 / 82.0 % at 4k / 8k / 12k / 16k, at its plateau (12k -> 16k on the "
        "same scenes: Panda 71.9 -> 74.0 %, p = 0.19; SO-101 84.0 -> 85.0 %, p = 0.73; every task p >= 0.05), below "
        "the 85 % ceiling; between-seed SD 0.5 points, the trials' own 1.2 used instead: 3 seeds for a 7-point MDE",
    ),
    # 4: the headline rows' 3 seeds measured a pooled paired SD of 2.2 points, an MDE of 7.2 (7.9 on the Panda claim)
    seeds=4,
    overrides=("--finetune=apft",),
    base="sim_base",
    paper_metric="Macro",
    claims=MULTI_EMBODIMENT.claims,
    comparisons=MULTI_EMBODIMENT.comparisons,
)
# The paper fine-tunes its G1 rows with Full-FT.
G1_VARIANTS_BASE = Study(
    name="g1_variants_base",
    title="Single-embodiment results on Unitree G1 Dex1 under the paper's protocol (pretrained base, Full-FT, 1/8 of the data)",
    conditions=_paper_rows("sim_g1", _G1_ROWS),
    budget=_PROTOCOL_PLACEHOLDER,
    seeds=3,
    base="sim_base",
    claims=G1_VARIANTS.claims,
)


# The paper's promise for a robot with little data: the SO-101 with 10 or 25 demonstrations of its
# task inside a Panda + G1 + SO-101 mixture (the others with all 200 per task), against the SO-101
# alone with the same demonstrations (seed k draws the same ones for both), from the base, AP-FT.
def _low_data_rows(demos: int, pool: int) -> tuple[Condition, ...]:
    fraction = f"episode_fraction={demos / pool}"
    rows = []
    for variant, label, extra in (
        ("baseline", "pi0.5", ()),
        ("kt_mix_film", "KT + Mix + FiLM (lin_swiglu_lin)", _PAPER_KT),
    ):
        rows += [
            Condition(
                f"mix_{variant}_{demos}",
                f"sim_panda_g1_so101/{variant}",
                f"{label}, Panda + G1 + SO-101 ({demos} SO-101 demos)",
                overrides=(*extra, f"--datasets.4.{fraction}"),
            ),
            Condition(
                f"so101_{variant}_{demos}",
                f"sim_panda_g1_so101/{variant}",
                f"{label}, SO-101 alone ({demos} demos)",
                overrides=(*extra, f"--datasets.0.{fraction}"),
                train_tasks=("orange_on_plate",),
            ),
        ]
    return tuple(rows)


SO101_LOW_DATA = Study(
    name="so101_low_data",
    title="A robot with little data: the SO-101 with 10 or 25 demonstrations, alone or inside a Panda + G1 + SO-101 mixture (pretrained base, AP-FT)",
    conditions=(*_low_data_rows(10, 200), *_low_data_rows(25, 200)),
    budget=replace(
        _PROTOCOL_PLACEHOLDER,
        subset=1.0,
        note="placeholder: 200 demos per task (the SO-101's 10 or 25 drawn per seed), 16000 steps; not chosen on the baseline yet",
    ),
    seeds=6,
    overrides=("--finetune=apft",),
    base="sim_base",
    comparisons=tuple(
        comparison
        for demos in (10, 25)
        for comparison in (
            *(
                Comparison(
                    f"mix_{v}_{demos}", f"so101_{v}_{demos}", "transfer from the other robots if higher", "so101"
                )
                for v in ("baseline", "kt_mix_film")
            ),
            Comparison(
                f"mix_kt_mix_film_{demos}",
                f"mix_baseline_{demos}",
                "knowing the body helps the low-data robot if higher",
                "so101",
            ),
        )
    ),
)

# ---- a robot the policy has never seen (issue 31) ------------------------------------------------
# The base: sim_base's weights trained on, Full-FT, on sim_base's corpus plus 16 generated training
# arms on can_in_mug (a second pretraining stage: both variants start from the same sim_base, so they
# differ only in the morphology modules, and each costs a fraction of a base from scratch); three
# seeds, so that the zero-shot rows get seed-level intervals. The KT variant reads its tokens
# through the zero-init gate (`kt_gate`), as every KT row started from a baseline base. Held out of
# it: the UR5e, the iiwa and 8 generated arms (train/presets.py UNSEEN_*), each on can_in_mug.
_UNSEEN_VARIANTS = (
    ("baseline", "pi0.5", ()),
    ("kt_mix_film", "KT + Mix + FiLM (lin_swiglu_lin)", _PAPER_KT),
)
UNSEEN_BASE = Study(
    name="unseen_base",
    title="A base for unseen robots: sim_base trained on with 16 generated arms added, pi0.5 and KT + Mix + FiLM, Full-FT",
    conditions=tuple(
        Condition(variant, f"sim_unseen_base/{variant}", label, overrides=extra)
        for variant, label, extra in _UNSEEN_VARIANTS
    ),
    budget=Budget(
        demos=150,
        train_steps=20_000,
        trials=50,
        curve_points=4,
        curve_trials=20,
        note="placeholder (uncalibrated): sim_base's 150 demos per task, 20k steps from sim_base; to be chosen on "
        "the baseline alone from its learning curve (its plateau), not into the 30-70 % band.",
    ),
    seeds=3,
    base="sim_base",
)


UNSEEN_DEMOS = (0, 10, 25, 50)  # demonstrations per held-out task; 0: the base evaluated untrained


def _unseen_rows(variant: str, label: str, extra: tuple[str, ...]) -> tuple[Condition, ...]:
    """One variant's rows: zero-shot and Full-FT from its own base, from scratch, and the base zero-shot on
    training arms (the in-distribution reference)."""
    held_out, train_arms = f"sim_unseen_held_out/{variant}", f"sim_unseen_train_arms/{variant}"
    return (
        *(
            Condition(
                f"{variant}_base_{n}",
                held_out,
                f"{label}, from the base, {n} demos" + (" (zero-shot)" if n == 0 else ""),
                overrides=extra,
                base_condition=variant,
                demos=n,
            )
            for n in UNSEEN_DEMOS
        ),
        *(
            Condition(
                f"{variant}_scratch_{n}",
                held_out,
                f"{label}, from scratch, {n} demos",
                overrides=extra,
                from_scratch=True,
                demos=n,
            )
            for n in UNSEEN_DEMOS[1:]
        ),
        Condition(
            f"{variant}_train_arms_0",
            train_arms,
            f"{label}, the base zero-shot on 8 training arms (in-distribution)",
            overrides=extra,
            base_condition=variant,
            demos=0,
        ),
    )


UNSEEN_INITS = {"base": UNSEEN_DEMOS, "scratch": UNSEEN_DEMOS[1:], "train_arms": (0,)}
UNSEEN_ROBOT = Study(
    name="unseen_robot",
    title="A robot the policy has never seen: the UR5e, the iiwa and 8 generated arms, zero-shot and with "
    "10 / 25 / 50 demonstrations, from the base or from scratch (Full-FT)",
    conditions=tuple(row for variant in _UNSEEN_VARIANTS for row in _unseen_rows(*variant)),
    budget=Budget(
        demos=50,
        train_steps=4000,
        trials=50,
        curve_points=2,
        curve_trials=20,
        note="placeholder (uncalibrated): 50 demos collected per held-out task (each row's 10 / 25 / 50 drawn by "
        "the seed), 4000 steps; to be chosen on the baseline alone (`--conditions baseline_base_50,baseline_scratch_50`: "
        "the steps where both plateau).",
    ),
    seeds=3,
    base="unseen_base",
    comparisons=(
        *(
            Comparison(
                f"kt_mix_film_{init}_{n}", f"baseline_{init}_{n}", "knowing the body helps on unseen robots if higher"
            )
            for init, demos in UNSEEN_INITS.items()
            for n in demos
        ),
        *(
            Comparison(f"{v}_base_{n}", f"{v}_scratch_{n}", "the base helps if higher")
            for v, _, _ in _UNSEEN_VARIANTS
            for n in UNSEEN_DEMOS[1:]
        ),
    ),
)

# The headline tables first: `study list` shows them in this order.
STUDIES: dict[str, Study] = {
    s.name: s
    for s in (
        DROID_VARIANTS,
        MULTI_EMBODIMENT,
        G1_VARIANTS,
        CHUNKS,
        AKT,
        BIAS_INIT,
        ENCODERS,
        FILM_AXIS_FRAME,
        ENV_STATE_INPUT,
        SIM_BASE,
        DROID_VARIANTS_APFT,
        MULTI_EMBODIMENT_APFT,
        G1_VARIANTS_BASE,
        SO101_LOW_DATA,
        UNSEEN_BASE,
        UNSEEN_ROBOT,
    )
}


def get_study(name: str) -> Study:
    if name not in STUDIES:
        raise StudyError(f"unknown study {name!r}; choose from {', '.join(STUDIES)} (`morphformer study list`)")
    return STUDIES[name]

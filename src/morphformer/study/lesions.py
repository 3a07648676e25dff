"""`morphformer study lesions`: what each morphology module of a trained checkpoint does
(docs/design/study.md, "Lesions").

A lesion is a reversible edit of a loaded `Pi05Policy`, a context manager (`lesioned`); `model/`
knows nothing of it, and the policy is intact again when the block exits:
- `kt_dropped`: the action rows do not read the kinematic tokens: the one softmax blocks their KT
  columns (the mask of the gated model), and the gated readout's gates (`kt_gate`) are zeroed;
- `film_zeroed`: FiLM's generator zeroed (gamma = beta = 0: the identity);
- `descriptors_shuffled`: FiLM reads the joint descriptors permuted across the robot's real
  joints, one fixed seeded derangement per robot;
- `mask_removed`: topology none; `mask_full`: the mask replaced by the hard mask on every layer.
A lesion that does not apply (no FiLM, no mask) is skipped, with the reason (`skip_reason`).

Each is measured against the intact policy on the same inputs: the flow-matching loss on fixed
seeded batches of the checkpoint's own training data, the same noise and times for every lesion
(the ratio lesioned / intact), and the closed-loop SR on the same trial seeds (paired scenes),
with McNemar's exact p-value on the discordant pairs.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import zlib
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from morphformer.errors import ConfigError, StudyError
from morphformer.evaluate.rollout import Condition as Task
from morphformer.evaluate.rollout import RolloutConfig, TrialResult
from morphformer.evaluate.stats import mcnemar_p
from morphformer.files import write_atomic
from morphformer.study.definitions import Evaluation, Study

if TYPE_CHECKING:  # torch and the model, imported where they run
    import torch

    from morphformer.data.transforms import PolicyBatch
    from morphformer.embodiment import EmbodimentBatch
    from morphformer.model import Pi05Policy
    from morphformer.model.morphology import Morphology
    from morphformer.policy import RobotPolicy

LESIONS = {
    "kt_dropped": "kinematic tokens dropped",
    "film_zeroed": "FiLM zeroed",
    "descriptors_shuffled": "descriptors shuffled across joints",
    "mask_removed": "mask removed",
    "mask_full": "mask replaced by Full",
}
JSON_FILE, MARKDOWN_FILE = "lesions.json", "lesions.md"
LossBatch = tuple["PolicyBatch", "torch.Tensor", "torch.Tensor"]  # (batch, noise [b, H, 32], time [b])


@dataclass(frozen=True)
class LesionOptions:
    trials: int = 50  # per task, seeds 0 .. trials-1 for intact and every lesion
    batches: int = 16  # loss batches, drawn as the trainer draws them
    batch_size: int = 32
    seed: int = 0  # draws the loss batches, their noise and times, and the descriptor permutations
    evaluation: Evaluation = dataclasses.field(default_factory=Evaluation)
    data_root: Path | None = None  # the training datasets' folders under here (by name), not where they were
    device: str = "cpu"

    def __post_init__(self) -> None:
        for name in ("trials", "batches", "batch_size"):
            if getattr(self, name) < 1:
                raise ConfigError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(self, name)}")

    def settings(self) -> dict[str, Any]:
        """What a lesions.json was made with (a rerun with other settings measures again)."""
        return {
            "trials": self.trials,
            "batches": self.batches,
            "batch_size": self.batch_size,
            "seed": self.seed,
            "evaluation": dataclasses.asdict(self.evaluation),
        }


# ---- the lesions -----------------------------------------------------------------------------


def skip_reason(model: Pi05Policy, name: str) -> str | None:
    """Why lesion `name` does not apply to `model`, or None when it does."""
    if name not in LESIONS:
        raise ConfigError(f"unknown lesion {name!r}; the lesions: {', '.join(LESIONS)}")
    morphology = model.morphology
    if morphology is None:
        return "no morphology modules"
    topology = morphology.config.topology
    if name in ("film_zeroed", "descriptors_shuffled") and morphology.film is None:
        return "no FiLM" + (" (only FiLM reads the descriptors)" if name == "descriptors_shuffled" else "")
    if name in ("mask_removed", "mask_full") and topology == "none":
        return "no mask (topology none)"
    if name == "mask_full" and topology == "full":
        return "the mask is Full already"
    return None


@contextlib.contextmanager
def _morphology_config(model: Pi05Policy, **changes) -> Iterator[None]:
    """The model's morphology config with `changes` (its `config` and its Morphology's alike)."""
    config, morphology = model.config, model.morphology.config
    changed = dataclasses.replace(morphology, **changes)
    model.config, model.morphology.config = config.replace(morphology=changed), changed
    try:
        yield
    finally:
        model.config, model.morphology.config = config, morphology


def _topology(model: Pi05Policy, kind: str) -> contextlib.AbstractContextManager:
    # a learned bias's own fields mean nothing without it (and `mix`/`linear` inits require `soft`)
    return _morphology_config(model, topology=kind, topology_init="zero", soft_per_head=False)


@contextlib.contextmanager
def _zeroed(params: Sequence[torch.nn.Parameter]) -> Iterator[None]:
    import torch

    saved = [p.detach().clone() for p in params]
    with torch.no_grad():
        for p in params:
            p.zero_()
    try:
        yield
    finally:
        with torch.no_grad():
            for p, value in zip(params, saved, strict=True):
                p.copy_(value)


def derangement(num_joints: int, robot: str, seed: int) -> np.ndarray:
    """A fixed seeded permutation of a robot's joints that moves every joint (one joint stays)."""
    rng = np.random.default_rng([seed, zlib.crc32(robot.encode())])
    identity = np.arange(num_joints)
    if num_joints < 2:
        return identity
    while True:
        perm = rng.permutation(num_joints)
        if (perm != identity).all():
            return perm


def shuffled(emb: EmbodimentBatch, seed: int) -> EmbodimentBatch:
    """`emb` with each row's real joints' descriptors permuted by its robot's `derangement`."""
    import torch

    descriptors = emb.descriptors.clone()
    for row, (robot, num_joints) in enumerate(zip(emb.names, emb.joint_mask.sum(1).tolist(), strict=True)):
        perm = torch.as_tensor(derangement(num_joints, robot, seed), device=descriptors.device)
        descriptors[row, :num_joints] = emb.descriptors[row, perm]
    return dataclasses.replace(emb, descriptors=descriptors)


@contextlib.contextmanager
def _shuffled_descriptors(morphology: Morphology, seed: int) -> Iterator[None]:
    tokens = morphology.tokens  # the only reader of the descriptors (through FiLM)
    morphology.tokens = lambda x_t, emb: tokens(x_t, shuffled(emb, seed))
    try:
        yield
    finally:
        del morphology.tokens


@contextlib.contextmanager
def lesioned(model: Pi05Policy, name: str, seed: int = 0) -> Iterator[None]:
    """`model` with lesion `name` inside the block; intact again after it (on an exception too)."""
    if (reason := skip_reason(model, name)) is not None:
        raise ConfigError(f"lesion {name} does not apply to this model: {reason}")
    morphology = model.morphology
    with contextlib.ExitStack() as stack:
        if name == "kt_dropped":
            stack.enter_context(_morphology_config(model, kt_gate=True))  # the softmax's KT columns blocked
            if morphology.readout_gate is not None:
                stack.enter_context(_zeroed([morphology.readout_gate]))
        elif name == "film_zeroed":
            stack.enter_context(_zeroed(list(morphology.film.parameters())))
        elif name == "descriptors_shuffled":
            stack.enter_context(_shuffled_descriptors(morphology, seed))
        else:
            stack.enter_context(_topology(model, "none" if name == "mask_removed" else "full"))
        yield


# ---- the measurements ------------------------------------------------------------------------


def loss_batches(checkpoint: Path, transform, options: LesionOptions) -> list[LossBatch]:
    """`options.batches` batches of the checkpoint's training datasets, drawn as the trainer draws
    them (`data.mixture`, seeded by `options.seed`), each with its own seeded noise and times."""
    import torch

    from morphformer.data.mixture import MixtureDataset, make_sampler
    from morphformer.model.pi05 import sample_time
    from morphformer.train.checkpoint import saved_config, stored_embodiments
    from morphformer.train.trainer import open_datasets

    config = saved_config(checkpoint)
    specs = config.datasets
    if options.data_root is not None:
        specs = tuple(
            dataclasses.replace(spec, root=str(Path(options.data_root) / Path(spec.root or spec.repo_id).name))
            for spec in specs
        )
    datasets = open_datasets(config.replace(datasets=specs), stored_embodiments(checkpoint), config.model.horizon)
    mixture = MixtureDataset(datasets, transform)
    sampler = make_sampler(datasets, options.batch_size, options.seed)
    batches = []
    for k in range(options.batches):
        batch = mixture.collate([mixture[key] for key in sampler.batch(k)])
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(int(np.random.SeedSequence([options.seed, k]).generate_state(1)[0]))
            noise, time = torch.randn(batch.actions.shape), sample_time(batch.actions.shape[0], torch.device("cpu"))
        batches.append((batch, noise, time))
    return batches


def flow_loss(model: Pi05Policy, batches: Sequence[LossBatch], device: str = "cpu") -> float:
    """The mean per-sample flow-matching loss over `batches` (their own noise and times)."""
    import torch

    total, count = 0.0, 0
    with torch.no_grad():
        for batch, noise, time in batches:
            batch = batch.to(device)
            losses = model.compute_losses(
                batch.obs, batch.actions, batch.action_dim_mask, batch.emb, noise.to(device), time.to(device)
            )
            flow = losses.get("flow", losses["loss"])
            total, count = total + flow.sum().item(), count + flow.numel()
    return total / count


def closed_loop(policy: RobotPolicy, tasks: Sequence[Task], config: RolloutConfig) -> dict[Task, list[TrialResult]]:
    """Trials of seeds `config.seeds()` per task, on one torch thread (as `study run` runs them)."""
    from morphformer.evaluate.rollout import trials_in_process
    from morphformer.study.runner import one_thread

    with one_thread():
        return {
            task: trials_in_process(
                dataclasses.replace(policy, default_embodiment=task[0]), task, config.seeds(), config
            )
            for task in tasks
        }


def paired(intact: Sequence[TrialResult], lesion: Sequence[TrialResult]) -> dict[str, Any]:
    """Successes of the lesioned trials against the intact ones of the same seeds."""
    if [t.seed for t in intact] != [t.seed for t in lesion]:
        raise ValueError("paired trials need the same seeds")
    pairs = [(a.success, b.success) for a, b in zip(intact, lesion, strict=True)]
    intact_only = sum(a and not b for a, b in pairs)
    lesion_only = sum(b and not a for a, b in pairs)
    successes = sum(b for _, b in pairs)
    return {
        "trials": len(pairs),
        "successes": successes,
        "sr": successes / len(pairs),
        "intact_only": intact_only,  # discordant pairs: intact succeeded, lesioned failed
        "lesion_only": lesion_only,
        "p_mcnemar": mcnemar_p(intact_only, lesion_only),
    }


def _label(task: Task) -> str:
    return f"{task[0]}/{task[1]}"


def _pooled(trials: Mapping[Task, Sequence[TrialResult]]) -> list[TrialResult]:
    """All tasks' trials as one paired sequence (task order, then seed)."""
    return [trial for task in trials for trial in trials[task]]


def measure(
    checkpoint: Path, tasks: Sequence[Task], options: LesionOptions, log: Callable[[str], None] = print
) -> dict:
    """Intact and every applicable lesion of a step folder: its lesions.json content."""
    from morphformer.model.configuration import variant_of
    from morphformer.policy import load_policy
    from morphformer.study.results import machine
    from morphformer.train.checkpoint import saved_config

    policy = load_policy(checkpoint, device=options.device)
    model = policy.model
    if model.morphology is None:
        raise ConfigError(f"{checkpoint}: a model without morphology modules has nothing to lesion")
    saved = saved_config(checkpoint)
    evaluation = options.evaluation
    rollout = RolloutConfig(
        trials=options.trials,
        replan_steps=evaluation.replan_steps,
        num_envs=evaluation.num_envs,
        max_steps=evaluation.max_steps,
        image_size=saved.model.vision.image_size,
    )
    batches = loss_batches(checkpoint, policy.transform, options)
    intact_loss, intact = flow_loss(model, batches, options.device), closed_loop(policy, tasks, rollout)
    log(f"intact: flow loss {intact_loss:.4f}, {sum(t.success for t in _pooled(intact))} successes")
    rows, skipped = [], []
    for name, label in LESIONS.items():
        if (reason := skip_reason(model, name)) is not None:
            skipped.append({"lesion": name, "label": label, "reason": reason})
            continue
        with lesioned(model, name, options.seed):
            loss, trials = flow_loss(model, batches, options.device), closed_loop(policy, tasks, rollout)
        row = {
            "lesion": name,
            "label": label,
            "flow_loss": loss,
            "loss_ratio": loss / intact_loss,
            **paired(_pooled(intact), _pooled(trials)),
            "tasks": {_label(task): paired(intact[task], trials[task]) for task in tasks},
        }
        log(f"{label}: flow loss x{row['loss_ratio']:.2f}, {row['successes']} successes")
        rows.append(row)
    pooled = _pooled(intact)
    return {
        "checkpoint": str(checkpoint),
        "step": policy.step,
        "variant": variant_of(saved.model.morphology) or saved.name,
        "settings": options.settings(),
        "tasks": [_label(task) for task in tasks],
        "intact": {
            "flow_loss": intact_loss,
            "trials": len(pooled),
            "successes": sum(t.success for t in pooled),
            "tasks": {_label(t): sum(trial.success for trial in intact[t]) for t in tasks},
        },
        "lesions": rows,
        "skipped": skipped,
        "machine": machine(),
    }


# ---- files and tables ------------------------------------------------------------------------


def markdown_table(result: Mapping[str, Any]) -> str:
    """The intact row, one row per lesion, then the skipped lesions with their reasons."""
    intact = result["intact"]
    trials = intact["trials"]
    lines = [
        "| | flow loss / intact | SR % (successes) | Δ SR | intact only / lesion only | McNemar p |",
        "|---|---:|---:|---:|---:|---:|",
        f"| intact | 1.00 | {100 * intact['successes'] / trials:.1f} ({intact['successes']}/{trials}) | | | |",
    ]
    for row in result["lesions"]:
        delta = 100 * (row["successes"] - intact["successes"]) / trials
        lines.append(
            f"| {row['label']} | {row['loss_ratio']:.2f} | {100 * row['sr']:.1f} ({row['successes']}/{trials}) "
            f"| {delta:+.1f} | {row['intact_only']} / {row['lesion_only']} | {row['p_mcnemar']:.2g} |"
        )
    skipped = "; ".join(f"{s['label']} ({s['reason']})" for s in result["skipped"])
    return "\n".join(lines) + ("\n\nSkipped: " + skipped + "." if skipped else "") + "\n"


def describe(result: Mapping[str, Any]) -> str:
    """lesions.md: what was measured, then the table."""
    settings = result["settings"]
    return (
        f"Lesions of {result['checkpoint']} (step {result['step']}, {result['variant']}) on "
        f"{', '.join(result['tasks'])}: the flow loss on {settings['batches']} batches of {settings['batch_size']} "
        f"training samples (the same noise and times for every row), and {settings['trials']} paired trials per task "
        f"(seeds 0-{settings['trials'] - 1}); McNemar's exact p against intact.\n\n" + markdown_table(result)
    )


def write(folder: Path, result: Mapping[str, Any]) -> Path:
    """lesions.json and lesions.md into `folder`; returns the JSON's path."""
    folder.mkdir(parents=True, exist_ok=True)
    write_atomic(folder / MARKDOWN_FILE, describe(result))
    write_atomic(folder / JSON_FILE, json.dumps(result, indent=1) + "\n")
    return folder / JSON_FILE


def read(path: Path) -> dict:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError) as err:
        raise StudyError(
            f"{path}: not a lesions file ({err}); delete it and rerun `morphformer study lesions`"
        ) from err


def checkpoint_tasks(checkpoint: Path) -> tuple[Task, ...]:
    """The sim tasks a checkpoint trained on (its datasets `local/<embodiment>_<task>`)."""
    from morphformer.study.runner import task_of
    from morphformer.train.checkpoint import saved_config

    return tuple(task_of(spec) for spec in saved_config(checkpoint).datasets)


def run_study_lesions(
    study: Study,
    out: Path,
    work: Path,
    seeds: int,
    conditions: tuple[str, ...],
    options: LesionOptions,
    log: Callable[[str], None] = print,
) -> list[Path]:
    """lesions.json and .md of each morphology condition and seed, from its final checkpoint under
    `work`, into `<out>/<condition>/seed_<k>/`; a file made with the same settings is kept. Runs not
    trained to the end yet are skipped with a line (a study is lesioned as its runs finish); none
    trained is an error."""
    from morphformer.study.runner import RunOptions, plan
    from morphformer.train.checkpoint import step_dir

    options = dataclasses.replace(options, evaluation=study.evaluation)
    written, untrained = [], []
    for job in plan(study, RunOptions(out, work, seeds, study.budget.trials, conditions=conditions)):
        if not job.config.model.morphology.enabled:
            log(f"{job.label}: no morphology modules, nothing to lesion")
            continue
        checkpoint = step_dir(job.config.run_dir, job.config.steps)
        if not checkpoint.is_dir():
            log(f"{job.label}: not trained to the end yet (no {checkpoint}), skipped")
            untrained.append(job.label)
            continue
        path = job.results_dir / JSON_FILE
        if path.is_file() and read(path)["settings"] == options.settings():
            log(f"{job.label}: {path} is there already")
        else:
            log(f"{job.label}: lesions of {checkpoint}")
            path = write(job.results_dir, measure(checkpoint, job.tasks, options, log))
        written.append(path)
    if untrained and not written:
        raise StudyError(
            f"no final checkpoint under {work} for {', '.join(untrained)}; `morphformer study run {study.name}` trains them"
        )
    return written


def report_section(study: Study, out: Path) -> str:
    """`study report`'s "Lesions" section: the table of every condition and seed with a
    lesions.json under `out` ("" when none has one)."""
    parts = []
    for condition in study.conditions:
        for path in sorted((Path(out) / condition.name).glob(f"seed_*/{JSON_FILE}")):
            result = read(path)
            parts.append(
                f"### {condition.label}, {path.parent.name.replace('_', ' ')} (step {result['step']})\n\n"
                + markdown_table(result)
            )
    if not parts:
        return ""
    return (
        "## Lesions\n\nEach morphology module taken out of the trained checkpoint (`morphformer study lesions`): "
        "the flow loss relative to intact on fixed training batches, and the SR on the same trial seeds, with "
        "McNemar's exact p on the discordant pairs.\n\n" + "\n".join(parts)
    )

"""`MorphPi05Policy`: LeRobot's policy interface around `morphformer.model.Pi05Policy`.

A LeRobot batch (normalised `observation.state` [b, J], cameras `observation.images.*`
[b, 3, h, w] in [0, 1], `task` strings, normalised `action` [b, H, J]) becomes morphformer's
`Observation` + zero-padded actions + the embodiment's `EmbodimentBatch`, with the same helpers
morphformer's own data pipeline uses (`build_prompt`, `resize_with_pad`, its tokenizers).
"""

from __future__ import annotations

from collections import deque

import draccus
import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import ACTION, OBS_STATE
from torch import Tensor

from lerobot_policy_morphformer.configuration_morph_pi05 import MorphPi05Config
from morphformer.data.tokenizer import PromptTokenizer, SentencePieceTokenizer, WordTokenizer
from morphformer.data.transforms import build_prompt, resize_with_pad
from morphformer.decoding import decode
from morphformer.embodiment import Embodiment, load_embodiment
from morphformer.embodiment.core import EmbodimentBatch, check_action_dims
from morphformer.embodiment.serialize import embodiment_from_dict, embodiment_to_dict
from morphformer.model import Observation, Pi05Config, Pi05Policy, get_config
from morphformer.model.configuration import MorphologyConfig


def _tokenizer(config: MorphPi05Config, dataset_meta) -> PromptTokenizer:
    """`config.tokenizer`: "word" (a fresh run fills `prompt_words` from the dataset's tasks) or SentencePiece."""
    if config.tokenizer != "word":
        return SentencePieceTokenizer.from_name(config.tokenizer)
    if not config.prompt_words:
        tasks = [str(t) for t in dataset_meta.tasks.index] if dataset_meta is not None else []
        config.prompt_words = WordTokenizer.from_tasks(tasks).vocab
    return WordTokenizer(list(config.prompt_words))


def _model_and_robot(config: MorphPi05Config) -> tuple[Pi05Config, Embodiment]:
    """A saved policy's own model config and robot; else the ones its flags select (a model preset,
    a robot description), then recorded in `config` so that they are saved with it."""
    flags = dict(
        horizon=config.chunk_size,
        num_steps=config.num_inference_steps,
        max_token_len=config.max_token_len,
        morphology=MorphologyConfig(**config.morphology_fields()),
    )
    if config.resolved_model:
        model_config = decode(Pi05Config, config.resolved_model, "policy config resolved_model")
        changed = [name for name, value in flags.items() if getattr(model_config, name) != value]
        if changed:  # a saved policy's model is fixed: its flags cannot silently say otherwise
            raise ValueError(
                f"--policy flags for {', '.join(changed)} differ from the saved policy's model "
                "(resolved_model); a saved policy keeps its model: train a new one to change it"
            )
        return model_config, embodiment_from_dict(config.resolved_embodiment, "policy config resolved_embodiment")
    model_config = get_config(config.model_preset).replace(**flags)
    embodiment = load_embodiment(config.embodiment, axis_frame=model_config.morphology.axis_frame)
    config.resolved_model = draccus.encode(model_config)
    config.resolved_embodiment = embodiment_to_dict(embodiment)
    return model_config, embodiment


class MorphPi05Policy(PreTrainedPolicy):
    config_class = MorphPi05Config
    name = "morph_pi05"

    def __init__(self, config: MorphPi05Config, dataset_stats=None, dataset_meta=None, **kwargs):
        super().__init__(config)
        config.validate_features()
        self.tokenizer = _tokenizer(config, dataset_meta)
        self.model_config, self.embodiment = _model_and_robot(config)
        check_action_dims([self.embodiment], self.model_config.max_action_dim, f"model_preset {config.model_preset!r}")
        if self.tokenizer.vocab_size > self.model_config.vocab_size:
            raise ValueError(
                f"--policy.tokenizer={config.tokenizer} has {self.tokenizer.vocab_size} ids but model_preset "
                f"{config.model_preset!r} embeds {self.model_config.vocab_size}; use --policy.model_preset=pi05"
            )
        self.model = Pi05Policy(self.model_config)
        if config.pretrained_pi05:
            from morphformer.model.convert import load_pretrained
            from morphformer.train.trainer import resolve_weights

            load_pretrained(self.model, resolve_weights(config.pretrained_pi05))
        if config.finetune == "apft":
            for module in (self.model.vision, self.model.projector, self.model.vlm):
                module.requires_grad_(False)
        self.camera_keys = sorted(config.image_features)
        self.reset()

    def reset(self) -> None:
        self._queue: deque[Tensor] = deque(maxlen=self.config.n_action_steps)

    def get_optim_params(self) -> list:
        return [p for p in self.parameters() if p.requires_grad]

    def _inputs(self, batch: dict) -> tuple[Observation, EmbodimentBatch]:
        state = batch[OBS_STATE]  # [b, J] normalised to [-1, 1]
        b, device = state.shape[0], state.device
        tasks = batch.get("task") or [""] * b
        length = self.model_config.max_token_len
        tokens = torch.full((b, length), self.tokenizer.pad_id, dtype=torch.long)
        for i, (task, s) in enumerate(zip(tasks, state.float().cpu().numpy(), strict=True)):
            ids = self.tokenizer.encode(build_prompt(task, s, self.model_config.state_bins))[:length]
            tokens[i, : len(ids)] = torch.tensor(ids)
        size = self.model_config.vision.image_size
        images = {key: torch.stack([resize_with_pad(im, size) for im in batch[key]]) for key in self.camera_keys}
        obs = Observation(
            images=images,
            image_masks={k: torch.ones(b, dtype=torch.bool, device=device) for k in images},
            tokens=tokens.to(device),
            token_mask=(tokens != self.tokenizer.pad_id).to(device),
        )
        emb = EmbodimentBatch.from_embodiments([self.embodiment]).repeat(b).to(device)
        return obs, emb

    def forward(self, batch: dict) -> tuple[Tensor, dict]:
        obs, emb = self._inputs(batch)
        actions = batch[ACTION]  # [b, H, J] normalised
        b, _, joints = actions.shape
        padded = torch.zeros(b, actions.shape[1], self.model_config.max_action_dim, device=actions.device)
        padded[..., :joints] = actions
        mask = torch.zeros(b, self.model_config.max_action_dim, dtype=torch.bool, device=actions.device)
        mask[:, :joints] = True
        loss = self.model.compute_loss(obs, padded, mask, emb).mean()
        return loss, {"loss": loss.item()}

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict, **kwargs) -> Tensor:
        obs, emb = self._inputs(batch)
        return self.model.sample_actions(obs, emb)[..., : self.embodiment.num_joints]  # [b, H, J] normalised

    @torch.no_grad()
    def select_action(self, batch: dict, **kwargs) -> Tensor:
        if not self._queue:
            chunk = self.predict_action_chunk(batch)[:, : self.config.n_action_steps]
            self._queue.extend(chunk.transpose(0, 1))  # n_action_steps x [b, J]
        return self._queue.popleft()

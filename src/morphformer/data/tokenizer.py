"""Prompt tokenizers with one interface: `encode(text) -> ids` (BOS first), `pad_id`, `vocab_size`, `save(dir)`.

- `WordTokenizer` (small presets): a closed vocabulary built from the datasets' task strings,
  the state-bin numbers 0..255 and the prompt's punctuation; words are split on whitespace and
  punctuation, so `"Task: pick cube, State: 3 250;\\nAction: "` is ~10 ids.
- `SentencePieceTokenizer` (real checkpoints): the PaliGemma SentencePiece model from a local
  `tokenizer.model` file or a hub id (resolved through `transformers`, offline-friendly when cached).
Both are saved next to a checkpoint (`tokenizer.json`, plus `tokenizer.model` for SentencePiece)
and restored with `load_tokenizer(dir)`.
"""

from __future__ import annotations

import json
import re
import shutil
from collections.abc import Iterable
from pathlib import Path
from typing import Protocol

from morphformer.errors import CheckpointError, ConfigError

TOKENIZER_FILE = "tokenizer.json"
SENTENCEPIECE_FILE = "tokenizer.model"
SPECIAL_TOKENS = ("<pad>", "<bos>", "<eos>", "<unk>")
PROMPT_PUNCTUATION = (":", ",", ";", "\n", ".")
# Words (letters/digits/apostrophes), each punctuation mark, and the newline as its own token.
_WORD_PATTERN = re.compile(r"[\w']+|\n|[^\w\s]")


class PromptTokenizer(Protocol):
    pad_id: int
    vocab_size: int

    def encode(self, text: str) -> list[int]: ...

    def save(self, directory: Path) -> None: ...


def split_words(text: str) -> list[str]:
    return _WORD_PATTERN.findall(text.lower())


class WordTokenizer:
    """Word-level vocabulary: specials, then punctuation, then numbers 0..state_bins-1, then task words."""

    def __init__(self, vocab: list[str]):
        self.vocab = list(vocab)
        self.ids = {word: i for i, word in enumerate(self.vocab)}
        self.pad_id, self.bos_id, self.eos_id, self.unk_id = (self.ids[t] for t in SPECIAL_TOKENS)

    @classmethod
    def from_tasks(cls, tasks: Iterable[str], state_bins: int = 256) -> WordTokenizer:
        fixed = [*SPECIAL_TOKENS, *PROMPT_PUNCTUATION, *map(str, range(state_bins)), "task", "state", "action", "env"]
        seen = set(fixed)
        words = []
        for task in sorted(set(tasks)):
            for word in split_words(task.replace("_", " ")):
                if word not in seen:
                    seen.add(word)
                    words.append(word)
        return cls(fixed + words)

    @property
    def vocab_size(self) -> int:
        return len(self.vocab)

    def encode(self, text: str) -> list[int]:
        return [self.bos_id] + [self.ids.get(word, self.unk_id) for word in split_words(text)]

    def save(self, directory: Path) -> None:
        (Path(directory) / TOKENIZER_FILE).write_text(json.dumps({"kind": "word", "vocab": self.vocab}, indent=0))


class SentencePieceTokenizer:
    """The PaliGemma SentencePiece tokenizer (257,152 ids with the image/loc tokens)."""

    def __init__(self, model_file: Path):
        import sentencepiece

        self.model_file = Path(model_file)
        try:
            self.processor = sentencepiece.SentencePieceProcessor(model_file=str(self.model_file))
        except (OSError, RuntimeError) as err:
            raise ConfigError(f"tokenizer {self.model_file}: not a SentencePiece model ({err})") from err
        self.pad_id = self.processor.pad_id() if self.processor.pad_id() >= 0 else 0
        self.bos_id = self.processor.bos_id()
        self.vocab_size = self.processor.get_piece_size()

    @classmethod
    def from_name(cls, name_or_path: str) -> SentencePieceTokenizer:
        """A `tokenizer.model` path, a folder holding one, or a hub id (e.g. google/paligemma-3b-pt-224)."""
        path = Path(name_or_path).expanduser()
        if path.is_dir():
            path = path / SENTENCEPIECE_FILE
        if path.is_file():
            return cls(path)
        try:
            from huggingface_hub import hf_hub_download

            return cls(Path(hf_hub_download(name_or_path, SENTENCEPIECE_FILE)))
        except Exception as err:  # offline, gated, unknown repo: all the same fix for the user
            raise ConfigError(
                f"tokenizer {name_or_path!r}: no local {SENTENCEPIECE_FILE} and the hub download failed ({err}); "
                f"pass a local path to the PaliGemma {SENTENCEPIECE_FILE}"
            ) from err

    def encode(self, text: str) -> list[int]:
        return [self.bos_id] + self.processor.encode(text)

    def save(self, directory: Path) -> None:
        shutil.copyfile(self.model_file, Path(directory) / SENTENCEPIECE_FILE)
        (Path(directory) / TOKENIZER_FILE).write_text(
            json.dumps({"kind": "sentencepiece", "model_file": SENTENCEPIECE_FILE})
        )


def make_tokenizer(kind: str, tasks: Iterable[str], state_bins: int = 256) -> PromptTokenizer:
    """`kind` = "word" (built from `tasks`) or a SentencePiece path / hub id."""
    if kind == "word":
        return WordTokenizer.from_tasks(tasks, state_bins)
    return SentencePieceTokenizer.from_name(kind)


def load_tokenizer(directory: Path) -> PromptTokenizer:
    path = Path(directory) / TOKENIZER_FILE
    try:
        data = json.loads(path.read_text())
        if data["kind"] == "word":
            return WordTokenizer(data["vocab"])
        return SentencePieceTokenizer(Path(directory) / data["model_file"])
    except (OSError, ValueError, KeyError, ConfigError) as err:
        raise CheckpointError(f"{path}: unreadable tokenizer ({err}); re-save the checkpoint") from err

"""A small SentencePiece model with PaliGemma's special ids, for tokenizer tests without a hub download."""

from __future__ import annotations

from pathlib import Path

from morphformer.data.tokenizer import SENTENCEPIECE_FILE


def write_sentencepiece_model(root: Path, task: str, vocab_size: int = 96) -> Path:
    """Trains a `vocab_size` model on prompts of `task` (pad 0, eos 1, bos 2, unk 3, as PaliGemma's);
    returns `root`/tokenizer.model, the file name a checkpoint and the hub use."""
    import sentencepiece

    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    corpus = root / "corpus.txt"
    corpus.write_text("\n".join(f"Task: {task}, State: {i} {255 - i};\nAction: " for i in range(256)))
    sentencepiece.SentencePieceTrainer.train(
        input=str(corpus),
        model_prefix=str(root / "tokenizer"),
        vocab_size=vocab_size,
        pad_id=0,
        eos_id=1,
        bos_id=2,
        unk_id=3,
        minloglevel=2,
    )
    return root / SENTENCEPIECE_FILE

"""`morphformer study`: the paper's tables rerun on the CPU benchmark (docs/design/study.md)."""

#!/usr/bin/env bash
# Set up .venv, check lint and formatting (ruff), then run the whole test suite offline.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/ruff check .
.venv/bin/ruff format --check .  # to format: .venv/bin/ruff format .
export HF_HUB_OFFLINE=1 HF_DATASETS_OFFLINE=1 TRANSFORMERS_OFFLINE=1 MUJOCO_GL="${MUJOCO_GL:-egl}"
exec .venv/bin/python -m pytest tests plugins/lerobot_policy_morphformer/tests "$@"

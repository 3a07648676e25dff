#!/usr/bin/env bash
# Create or refresh .venv with morphformer (editable, with its `ray` extra), its LeRobot plugin and the test tools.
# Interpreter: $PYTHON if set, else python3.12 (on pyenv machines: PYENV_VERSION=3.12.1).
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PYTHON:-python3.12}"
if ! "$PY" --version >/dev/null 2>&1 && command -v pyenv >/dev/null 2>&1; then
  export PYENV_VERSION="${PYENV_VERSION:-3.12.1}"  # a pyenv shim that needs a version picked
fi
if ! "$PY" -c 'import sys; sys.exit(sys.version_info < (3, 12))' 2>/dev/null; then
  echo "error: $PY is not Python >= 3.12; set PYTHON to a Python 3.12 interpreter" >&2
  exit 2
fi
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
pip_install() {  # pip's own exit status counts; the machine-specific index warnings are dropped
  .venv/bin/python -m pip install -q "$@" 2>&1 | { grep -v "^WARNING: Location" || true; }
  return "${PIPESTATUS[0]}"
}
pip_install --upgrade pip
pip_install -e ".[test,ray]" -e ./plugins/lerobot_policy_morphformer  # the tests run `--ray` on an embedded Ray
# openpi-client (the policy server's test client) declares numpy<2 but runs on numpy 2: no deps.
pip_install --no-deps openpi-client==0.1.2
.venv/bin/python -c "import morphformer, lerobot_policy_morphformer"

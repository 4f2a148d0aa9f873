#!/usr/bin/env bash
# Create .venv (or $ERGOSKEL_VENV) with the stack and its dependencies installed editable.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${ERGOSKEL_VENV:-.venv}"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --upgrade pip
"$venv/bin/python" -m pip install --quiet -r requirements.txt ${ERGOSKEL_PIP_EXTRA:-}
pkgs=()
for p in ergoskel_common ergoskel_sensing ergoskel_estimation ergoskel_control ergoskel_motor_sim ergoskel_runtime ergoskel_trials ergoskel_lab ergoskel_safety_proof ergoskel_cli; do
  pkgs+=(-e "src/$p")
done
"$venv/bin/python" -m pip install --quiet --no-deps "${pkgs[@]}"
echo "ready: $venv (activate with: source $venv/bin/activate)"

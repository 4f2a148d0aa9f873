#!/usr/bin/env bash
# Create .venv (or $ERGOSKEL_VENV) with the stack and its dependencies installed editable.
# One line per step; pip speaks only on errors.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${ERGOSKEL_VENV:-.venv}"
if [ ! -x "$venv/bin/python" ]; then
  echo "creating $venv"
  python3 -m venv "$venv"
fi
pip=("$venv/bin/python" -m pip --quiet --disable-pip-version-check)
echo "upgrading pip"
"${pip[@]}" install --upgrade pip
echo "installing requirements.txt"
"${pip[@]}" install -r requirements.txt ${ERGOSKEL_PIP_EXTRA:-}
pkgs=()
for p in ergoskel_common ergoskel_sensing ergoskel_estimation ergoskel_view ergoskel_control ergoskel_motor_sim ergoskel_drive ergoskel_runtime ergoskel_trials ergoskel_lab ergoskel_safety_proof ergoskel_cli; do
  pkgs+=(-e "src/$p")
done
echo "installing the ergoskel packages (editable)"
"${pip[@]}" install --no-deps "${pkgs[@]}"
echo "ready: $venv (activate with: source $venv/bin/activate)"

#!/usr/bin/env bash
# Run every test of the stack in .venv (or $ERGOSKEL_VENV); ROS node tests skip without rclpy.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${ERGOSKEL_VENV:-.venv}"
exec "$venv/bin/python" -m pytest "$@"

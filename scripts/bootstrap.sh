#!/usr/bin/env bash
# Create .venv and install the pinned dependency set when it is missing or the lock changed.
# Sourced by ./medirl.sh and ./test.sh; safe to run repeatedly.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${MEDIRL_VENV:-$ROOT/.venv}"
PY="${PYTHON:-python3.11}"
command -v "$PY" >/dev/null 2>&1 || PY=python3
STAMP="$VENV/.medirl-lock"
want="$(cat "$ROOT/requirements/lock.txt" "$ROOT/requirements/no-deps.txt" "$ROOT/pyproject.toml" | sha256sum | cut -d' ' -f1)"
if [ ! -x "$VENV/bin/python" ] || [ "$(cat "$STAMP" 2>/dev/null)" != "$want" ]; then
  echo "[bootstrap] installing pinned dependencies into $VENV (first run takes a few minutes)" >&2
  [ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"
  LOG="$VENV/install.log"
  if ! { "$VENV/bin/python" -m pip install -q --upgrade pip \
         && "$VENV/bin/python" -m pip install -q -r "$ROOT/requirements/lock.txt" \
         && "$VENV/bin/python" -m pip install -q --no-deps -r "$ROOT/requirements/no-deps.txt" \
         && "$VENV/bin/python" -m pip install -q --no-deps --no-build-isolation -e "$ROOT"; } >"$LOG" 2>&1; then
    grep -v "is ignored: it is neither a file nor a directory" "$LOG" | tail -30 >&2
    echo "[bootstrap] installation failed; full log: $LOG" >&2
    exit 1
  fi
  echo "$want" > "$STAMP"
fi
export PATH="$VENV/bin:$PATH"

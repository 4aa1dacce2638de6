#!/usr/bin/env bash
# The whole test suite: lint (ruff), types (mypy on the math packages), then pytest.
# Creates .venv with the pinned dependencies first if needed. Extra args go to pytest.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$ROOT/scripts/bootstrap.sh"
cd "$ROOT"
echo "== ruff"
ruff check .
echo "== mypy (src/medirl/irl, src/medirl/eval)"
mypy src/medirl/irl src/medirl/eval
echo "== pytest"
exec python -m pytest -n 2 "$@"

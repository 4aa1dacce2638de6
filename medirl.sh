#!/usr/bin/env bash
# Run the medirl CLI, creating .venv with the pinned dependencies first if needed.
#   ./medirl.sh demo --out runs/demo
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$ROOT/scripts/bootstrap.sh"
exec medirl "$@"

#!/usr/bin/env bash
# The whole test suite: lint (ruff), types (mypy --strict on the whole package), then pytest.
# Creates .venv with the pinned dependencies first if needed. Extra args go to pytest.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$ROOT/scripts/bootstrap.sh"
cd "$ROOT"
echo "== ruff"
ruff check .
echo "== mypy (src/medirl, strict)"
mypy src/medirl
# The report's browser test (tests/experiments) needs Debian's chromium; install it where we can
# (root with apt-get, e.g. CI), else that test skips with its reason.
if ! command -v chromium >/dev/null && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
  echo "== installing chromium (report browser test)"
  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null) \
    || echo "chromium could not be installed; the browser test will skip"
fi
echo "== pytest"
exec python -m pytest -n 2 "$@"

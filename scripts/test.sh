#!/usr/bin/env bash
# Set up (once) and run the test suite: the README's second quick-start command.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${OHMDRIVE_VENV:-.venv}"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --upgrade pip
"$venv/bin/python" -m pip install --quiet -e ".[test]"
# One worker per CPU (pytest-xdist); OHMDRIVE_TEST_WORKERS=0 runs in this process. The 15
# slowest tests are listed at the end (the suite should stay near 8 minutes in CI).
exec "$venv/bin/python" -m pytest -q -n "${OHMDRIVE_TEST_WORKERS:-auto}" --durations=15 "$@"

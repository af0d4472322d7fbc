#!/usr/bin/env bash
# Build the documentation site into docs/_build/html (warnings are errors); the gallery
# examples in examples/ are executed. Open docs/_build/html/index.html in a browser.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${OHMDRIVE_VENV:-.venv}"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --upgrade pip
"$venv/bin/python" -m pip install --quiet -e ".[docs]"
rm -rf docs/_build docs/auto_examples
MPLBACKEND=Agg exec "$venv/bin/python" -m sphinx -W --keep-going -b html docs docs/_build/html "$@"

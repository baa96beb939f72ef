#!/usr/bin/env bash
# The README's test command: set up (idempotent), lint, then the test suite.
# Extra arguments go to pytest, e.g. `bash scripts/test.sh -m slow`.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
.venv/bin/ruff check mjswarm tests scripts docs
.venv/bin/python -m pytest -q "$@"

#!/usr/bin/env bash
# Regenerate the bundled bags (lasa_demo, lasa_train, lasa_short) identically: fixed seeds, deterministic writer.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
exec "$ROOT/.venv/bin/movrec" make-bag --bundled --bags-dir "$ROOT/bags" "$@"

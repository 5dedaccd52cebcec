#!/usr/bin/env bash
# Install everything needed and run the paper's experiment: napose reproduce [ARGS...].
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

bash scripts/bootstrap.sh cli,peers,plot
exec .venv/bin/napose reproduce "$@"

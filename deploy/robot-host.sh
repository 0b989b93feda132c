#!/usr/bin/env bash
# A robot host of a multi-host colony.  Usage: robot-host.sh ENDPOINT COLONY IDS [CREDENTIALS_DIR]
# CREDENTIALS_DIR (a secure colony, `pega run --secure`): holds robot-K.json (mode 0600) for each id,
# copied from the world host's RUN_DIR/secrets/.
set -euo pipefail
endpoint=${1:?usage: robot-host.sh tcp/ADDRESS:PORT COLONY IDS [CREDENTIALS_DIR]}
colony=${2:?colony name}
ids=${3:?robot ids, e.g. 4-7}
here=$(cd "$(dirname "$0")/.." && pwd)
if [ -n "${4:-}" ]; then
    exec "$here/.venv/bin/pega" robots --connect "$endpoint" --colony "$colony" --ids "$ids" --credentials-dir "$4"
fi
exec "$here/.venv/bin/pega" robots --connect "$endpoint" --colony "$colony" --ids "$ids"

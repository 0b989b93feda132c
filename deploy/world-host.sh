#!/usr/bin/env bash
# Router + world host of a multi-host colony.  Usage: world-host.sh ENDPOINT COLONY [pega run options...]
set -euo pipefail
endpoint=${1:?usage: world-host.sh tcp/ADDRESS:PORT COLONY [pega run options]}
colony=${2:?colony name}
shift 2
here=$(cd "$(dirname "$0")/.." && pwd)
exec "$here/.venv/bin/pega" run --listen "$endpoint" --colony "$colony" "$@"

#!/usr/bin/env bash
# A robot host of a multi-host colony.  Usage: robot-host.sh ENDPOINT COLONY IDS
set -euo pipefail
endpoint=${1:?usage: robot-host.sh tcp/ADDRESS:PORT COLONY IDS}
colony=${2:?colony name}
ids=${3:?robot ids, e.g. 4-7}
here=$(cd "$(dirname "$0")/.." && pwd)
exec "$here/.venv/bin/pega" robots --connect "$endpoint" --colony "$colony" --ids "$ids"

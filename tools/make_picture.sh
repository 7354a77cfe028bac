#!/usr/bin/env bash
# The README's picture: the main job's run (`make run`: fig6_9_active_passive, single process, lockstep),
# drawn by `traction report`, its time series copied to OUT/fig6_9_active_passive.png.
#
#   bash tools/make_picture.sh [OUT [BAG]]   (OUT defaults to docs/; `make picture` runs it after set-up)
#
# BAG: a bag that run already recorded, drawn instead of running it again.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
OUT="${1:-$ROOT/docs}"
BAG="${2:-}"
TRACTION="$ROOT/.venv/bin/traction"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
mkdir -p "$OUT"
if [ -z "$BAG" ]; then
    BAG="$WORK/fig6_9_active_passive.mcap"
    "$TRACTION" run fig6_9_active_passive --single-process --out "$BAG" >"$WORK/run.log"
fi
"$TRACTION" report "$BAG" --out "$WORK/report" >/dev/null
cp "$WORK/report/timeseries.png" "$OUT/fig6_9_active_passive.png"
echo "$OUT/fig6_9_active_passive.png"

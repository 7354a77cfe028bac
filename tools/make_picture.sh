#!/usr/bin/env bash
# The README's picture: the main job's run (`make run`: fig6_9_active_passive, single process, lockstep),
# drawn by `traction report`, its time series copied to OUT/fig6_9_active_passive.png.
#
#   bash tools/make_picture.sh [OUT]      (OUT defaults to docs/; `make picture` runs it after set-up)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
OUT="${1:-$ROOT/docs}"
TRACTION="$ROOT/.venv/bin/traction"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
mkdir -p "$OUT"
"$TRACTION" run fig6_9_active_passive --single-process --out "$WORK/fig6_9_active_passive.mcap" >"$WORK/run.log"
"$TRACTION" report "$WORK/fig6_9_active_passive.mcap" --out "$WORK/report" >/dev/null
cp "$WORK/report/timeseries.png" "$OUT/fig6_9_active_passive.png"
echo "$OUT/fig6_9_active_passive.png"

#!/usr/bin/env bash
# Drives the release binary under Xvfb through the diagnose flow; screenshots to $OUT.
set -euo pipefail
OUT=${OUT:-/tmp/shots}; mkdir -p "$OUT"
export DISPLAY=:99 STEERTUNE_CONFIG_DIR=$(mktemp -d) LIBGL_ALWAYS_SOFTWARE=1
pkill -f "target/release/steertune" || true; sleep 0.5
target/release/steertune >/tmp/app.log 2>&1 &
sleep 6
xdotool search --name SteerTune | head -1 | xargs -I{} xdotool windowsize {} 1600 1000; sleep 1
import -window root "$OUT/01-launch.png"
xdotool mousemove 81 501 click 1; sleep 1          # expand demo-hatch-1330
xdotool mousemove 122 588 click 1; sleep 1.5       # its 50 km/h run
import -window root "$OUT/02-time-series.png"
xdotool mousemove 963 43 click 1; sleep 1          # What is missing?
xdotool mousemove 482 75 click 1; sleep 1.0        # Diagnose
import -window root "$OUT/03-diagnosing.png"
sleep 9
import -window root "$OUT/04-found.png"
xdotool mousemove 371 203 click 1; sleep 0.6       # Add column_friction and fit
import -window root "$OUT/05-fitting.png"
sleep 5
import -window root "$OUT/06-added.png"
xdotool mousemove 1150 700; for i in $(seq 1 25); do xdotool click 5; done; sleep 1
import -window root "$OUT/07-where.png"

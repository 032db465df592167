#!/usr/bin/env bash
# Screenshots of the car flow ("From log to simulator") from the real window under Xvfb, for
# docs/: the measured RAV4 example through data, car and manoeuvres, the fit with validation, and
# what is missing. Needs xvfb, imagemagick and xdotool (apt-get install -y xvfb imagemagick
# xdotool) and a built window (cargo build --bin steertune). Coordinates are for a 1600x1000
# window; rerun by hand after changing the panel's layout, and look at what it wrote.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${STEERTUNE_BIN:-target/debug/steertune}
out=docs
cfg=$(mktemp -d)
export DISPLAY=:97
Xvfb :97 -screen 0 1600x1000x24 >/dev/null 2>&1 &
xvfb=$!
[ -n "${KEEP:-}" ] || trap 'kill $xvfb 2>/dev/null; pkill -f "$bin" 2>/dev/null || true; rm -rf "$cfg"' EXIT
sleep 2
# A fresh configuration: the first start loads the demo, then the measured example replaces it.
LIBGL_ALWAYS_SOFTWARE=1 STEERTUNE_CONFIG_DIR=$cfg "$bin" >/dev/null 2>&1 &
sleep 12
w=$(xdotool search --name SteerTune | head -1)
xdotool windowmove "$w" 0 0 windowsize "$w" 1600 1000
sleep 3
shot() { import -window root "$cfg/full.png"; convert "$cfg/full.png" -crop "$2" "$out/$1"; }
click() { xdotool mousemove "$1" "$2" click 1; sleep "${3:-2}"; }
click 498 12 10              # Load measured example
click 438 43 3               # the "From log to simulator" tab (the runs panel has widened)
shot screenshot-car-flow-steps-1-3.png 800x560+360+85
# Hold out half, as the README's figures do (the slider moves in 5 % steps), then fit.
xdotool mousemove 505 393 mousedown 1 sleep 0.3 mousemove 515 393 sleep 0.2 mousemove 533 393 sleep 0.3 mouseup 1
sleep 1
click 859 393 30             # Fit and validate
shot screenshot-car-flow-step-4.png 800x600+360+360
click 425 913 3              # Use the fitted car
xdotool mousemove 700 600; for _ in 1 2 3 4 5 6 7 8 9 10; do xdotool click 5; done; sleep 2
click 425 835 45             # Diagnose this car (the RAV4's highway minute: nothing in the library explains it)
xdotool mousemove 700 600; for _ in 1 2 3 4 5 6 7 8 9 10; do xdotool click 5; done; sleep 2
shot screenshot-car-flow-steps-5-7.png 800x200+360+770

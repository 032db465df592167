#!/usr/bin/env bash
# Regenerates the bundled demo data (assets/demo/<car>/) with SteerTune's own generator.
#
# Every file made here is SYNTHETIC: five demo cars modelled on Table 1 of Katzourakis et al.
# (2012) (kerb masses 1330, 970, 1374, 1730 and 1405 kg, different steering ratios and assist;
# base presets in cars/), each driven through the paper's Table 2 conditions (b = 35 and 55 m,
# about 25 and 50 km/h, every condition twice) by the preview driver with a human-like steering
# remnant and logger-like sensor noise.
#
# Spoiler: some cars carry a physical effect the paper's model lacks, for the user to discover:
#   demo-hatch-1330      column friction   (friction_torque = 0.4 Nm)
#   demo-small-970       none (a clean control car)
#   demo-suv-1374        body roll seen by the accelerometer (roll_gradient = 0.006 rad per m/s^2)
#   demo-crossover-1730  axle balance, understeer (rear_stiffness_ratio = 0.4)
#   demo-sedan-1405      speed-dependent assist (assist_speed_factor = 0.03 s/m)
# Each car's TRUTH.json records the true parameters.
#
# Usage: assets/demo/make_demo.sh [path/to/steertune]   (default: cargo run --release --)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
if [[ $# -ge 1 ]]; then st=("$1"); else st=(cargo run --quiet --release --manifest-path "$here/../../Cargo.toml" --); fi

# car  effect-spec (or -)  seed
cars=(
  "demo-hatch-1330     column_friction:friction_torque=0.4      11"
  "demo-small-970      -                                         12"
  "demo-suv-1374       body_roll:roll_gradient=0.006             13"
  "demo-crossover-1730 axle_balance:rear_stiffness_ratio=0.4     14"
  "demo-sedan-1405     speed_assist:assist_speed_factor=0.03     15"
)

for line in "${cars[@]}"; do
  read -r car effect seed <<<"$line"
  out="$here/$car"
  rm -rf "$out"
  effect_args=()
  [[ "$effect" != "-" ]] && effect_args=(--effect "$effect")
  # Table 2 drove every condition twice: two data sets with different seeds (different remnant,
  # noise and speed error), written side by side as run1/ and run2/.
  for rep in 1 2; do
    "${st[@]}" synth --preset "$here/cars/$car.json" "${effect_args[@]}" \
      --speeds 25,50 --cone-distances 35,55 --start-x 20 --seed "$((seed * 10 + rep))" --out "$out/run$rep"
  done
done

# Keep the demo small (~3 MB): the logger's own channels at the logger's resolution (the values
# are already quantised/noisy at that level), without the generator's extra truth columns
# (x_m, y_m, y_desired_m, wheel_angle_deg). Metadata lines pass through unchanged.
for f in "$here"/*/run*/*.csv; do
  awk -F, 'BEGIN { OFS = "," }
    /^#/ { print; next }
    !hdr { hdr = 1; for (i = 1; i <= NF; i++) col[$i] = i
           print "time_s", "speed_kmh", "steer_angle_deg", "steer_torque_nm", "lat_acc_g", "yaw_rate_dps"; next }
    { printf "%.2f,%.2f,%.1f,%.3f,%.4f,%.2f\n", $col["time_s"], $col["speed_kmh"], $col["steer_angle_deg"],
             $col["steer_torque_nm"], $col["lat_acc_g"], $col["yaw_rate_dps"] }' "$f" > "$f.tmp" && mv "$f.tmp" "$f"
done
# A logger-style export of one run for trying the column-mapping dialog: semicolons, other column
# names and units, the angle positive to the right, and no torque channel.
mkdir -p "$here/../examples"
awk -F, 'BEGIN { print "Time;Speed;SteerAngleRight;LatAcc"; print "ms;m/s;rad;m/s2" }
  /^#/ || /^time_s/ { next }
  { printf "%d;%.3f;%.5f;%.4f\n", $1 * 1000 + 0.5, $2 / 3.6, -$3 * 3.14159265358979 / 180, $5 * 9.81 }' \
  "$here/demo-small-970/run1/synth_b35_v50.csv" > "$here/../examples/logger-no-torque.csv"
du -sh "$here" "$here/../examples"

#!/usr/bin/env bash
# Renders the seven standard benchmark views of benches/locations (the classical Mandelbrot
# set: --scheme picard, each at its own max_iter) twice, at the default colouring and with
# distance-estimate relief (--colour slope), into docs/img/ for the README's gallery.
#
#   [JUNGCK=BINARY] [SIZE=480x270] scripts/gallery.sh [OUTDIR]
#
# Needs the release binary (cargo build --release -p jungck-cli) and python3 (for 2/zoom).
set -euo pipefail
dir=$(dirname "$0")/../benches/locations
out=${1:-$(dirname "$0")/../docs/img}
bin=${JUNGCK:-target/release/jungck}
size=${SIZE:-480x270}
w=${size%x*}
h=${size#*x}
mkdir -p "$out"
# shellcheck source=scripts/locations.sh
. "$(dirname "$0")/locations.sh"
for name in shallow 1e14 1e50 5e113 5e227 4e533 1e1086; do
  view_args "$dir/$name.toml"
  args+=(--width "$w" --height "$h")
  "$bin" "${args[@]}" --out "$out/$name.png"
  "$bin" "${args[@]}" --colour slope --samples 4 --out "$out/$name-slope.png"
  echo "$name"
done

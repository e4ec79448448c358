#!/usr/bin/env bash
# docs/img/zoom.png: six frames of the README's zoom (rendered at 320x180), 0, 3, 6, 9, 12
# and 14.3 octaves in, in two rows. Needs ffmpeg (for the contact sheet).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${JUNGCK:-target/release/jungck}
[ -x "$bin" ] || cargo build --release -q -p jungck-cli
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$bin" zoom mandelbrot --scheme picard --center=-0.7453+0.1127i --radius 1e-4 --radius-start 2 \
  --max-iter 1500 --width 320 --height 180 --fps 30 --frames "$work" -q
n=$(ls "$work"/frame_*.png | wc -l)
inputs=()
for k in 0 90 180 270 360 $((n - 1)); do
  inputs+=(-i "$work/$(printf 'frame_%05d.png' "$k")")
done
ffmpeg -v error -y "${inputs[@]}" -filter_complex \
  "[0][1][2]hstack=inputs=3[top];[3][4][5]hstack=inputs=3[bottom];[top][bottom]vstack" \
  docs/img/zoom.png
echo "wrote docs/img/zoom.png from $n frames"

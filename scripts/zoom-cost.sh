#!/usr/bin/env bash
# The cost of a zoom video by strips against rendering every frame as a still: a 1280x720,
# 30 fps zoom from radius 2 to a benchmark view's radius at one octave per second about its
# centre (the classical set, its max-iter; default the 1e50 view: 166 s, 4 983 frames).
#
#   scripts/zoom-cost.sh [VIEW] [SAMPLES]     (VIEW: a name in benches/locations, default 1e50;
#                                              JUNGCK=BIN times another build)
#
# Strips: `jungck zoom --estimate SAMPLES` (SAMPLES strips spread evenly over the depth, each
# with its own preparation as the video pays it, times the number of strips, plus the first
# frame assembled and PNG-encoded three times, times the number of frames; the H.264 encoding,
# which either way needs, is left out). Frame by frame: SAMPLES stills (default 12) at frames
# spread evenly over the depth, each a whole `jungck mandelbrot` process at the frame's radius,
# their mean times the number of frames. The two are interleaved — the stills in two halves,
# before and after the strips — so a drift of the host's speed falls on both. Prints seconds
# and the ratio; names the CPU.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/locations.sh
view=${1:-1e50}
samples=${2:-12}
bin=${JUNGCK:-target/release/jungck}
[ -x "$bin" ] || cargo build --release -q -p jungck-cli
view_args "benches/locations/$view.toml"
# `args` = mandelbrot --scheme picard --center=C --radius R --max-iter IT -q
center=${args[3]}
r_end=${args[5]}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fps=30
octaves=$(python3 -c "import math; from decimal import Decimal as D; print(math.log2(2/float(D('$r_end'))))")
frames=$(python3 -c "print(round($octaves * $fps))")
radius_of() { # frame k's radius: 2 (r_end/2)^(k/(N-1)), 60 digits
  python3 -c "from decimal import Decimal as D, getcontext as g; g().prec=60; print(D(2) * (D('$r_end')/D(2)) ** (D($1)/D($frames - 1)))"
}
still() { # seconds of one still render at frame k
  local r s e
  r=$(radius_of "$1")
  s=$(date +%s.%N)
  "$bin" mandelbrot --scheme picard "$center" --radius "$r" --max-iter "$it" --width 1280 \
    --height 720 -q --out "$work/still.png"
  e=$(date +%s.%N)
  python3 -c "print($e - $s)"
}
echo "CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'), $(nproc) threads"
echo "zoom: $view, $frames frames 1280x720 at $fps fps from radius 2 to $r_end, max-iter $it"
total=0
half=$((samples / 2))
for i in $(seq 0 $((half - 1))); do
  k=$(( (2 * i) * (frames - 1) / (samples - 1) ))
  t=$(still "$k"); total=$(python3 -c "print($total + $t)")
  echo "  still at frame $k: $t s"
done
"$bin" zoom mandelbrot --scheme picard "$center" --radius "$r_end" --radius-start 2 \
  --max-iter "$it" --width 1280 --height 720 --fps $fps --speed 1 --estimate "$samples" \
  >"$work/estimate.txt" 2>"$work/zoom.log"
cat "$work/zoom.log" "$work/estimate.txt"
strips=$(sed -n 's/^estimate: \([0-9.]*\) s.*/\1/p' "$work/estimate.txt")
for i in $(seq 0 $((samples - half - 1))); do
  k=$(( (2 * i + 1) * (frames - 1) / (samples - 1) ))
  t=$(still "$k"); total=$(python3 -c "print($total + $t)")
  echo "  still at frame $k: $t s"
done
python3 - "$total" "$samples" "$frames" "$strips" <<'EOF'
import sys
total, n, frames, strips = float(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
per = total / n
est = per * frames
print(f"frame by frame: {per:.2f} s per still x {frames} frames = {est:.0f} s (estimated)")
print(f"strips and frames (estimated): {strips:.0f} s; frame by frame / strips = {est / strips:.1f}x")
EOF

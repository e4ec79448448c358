#!/usr/bin/env bash
# Renders the standard deep-zoom benchmark views of benches/locations (the classical
# Mandelbrot set: --scheme picard) at 1280x720 with their max_iter, prints the wall time of the
# whole process, then renders each view again with --check-mpfr: CHECK (default 100) pixels
# sampled from the 1280x720 image, recomputed in direct per-pixel MPFR. The check costs what
# MPFR costs: about 0.06 s per pixel and core at 1e50, 0.9 s at 5e227, 3.2 s at 1e1086.
#
#   [CHECK=N] [JUNGCK=BINARY] scripts/bench-locations.sh [DIR] [--no-check]
#   [JUNGCK=BINARY] [ROUNDS=N] [VIEWS="1e14 1e50"] scripts/bench-locations.sh --against BASE [DIR]
#
# --against BASE compares two builds: ROUNDS (default 5) rounds, each rendering every view
# with both binaries back to back (BASE first in odd rounds, second in even ones), so that
# both see the same host; per view it prints the median wall time of each and the median and
# range of the per-round ratio BASE / BINARY (above 1: BINARY is faster), and says where the
# two builds' counts differ. No MPFR check.
#
# Before and after the views it prints a host-speed probe: the 1e14 view at 320x180 on one
# thread, the fastest of three runs. A shared VM's speed can swing by 60 % within minutes, and
# every view's time moves with the probe, so compare rounds whose probes agree (of the same
# binary: the probe is the build under test).
#
# Needs the release binary (cargo build --release -p jungck-cli) and python3 (for 2/zoom).
set -euo pipefail
dir=$(dirname "$0")/../benches/locations
check=
against=
while [ $# -gt 0 ]; do
  case $1 in
    --no-check) check=$1 ;;
    --against) against=${2:-}; shift ;;
    *) dir=$1 ;;
  esac
  shift
done
bin=${JUNGCK:-target/release/jungck}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
n=${CHECK:-100}
now() { date +%s.%N; }
# shellcheck source=scripts/locations.sh
. "$(dirname "$0")/locations.sh"
probe() {
  [ -f "$dir/1e14.toml" ] || return 0
  view_args "$dir/1e14.toml"
  local best=
  for _ in 1 2 3; do
    local s e
    s=$(now)
    RAYON_NUM_THREADS=1 "$bin" "${args[@]}" --width 320 --height 180 --out "$out/probe.png"
    e=$(now)
    best=$(python3 -c "print(min($e - $s, ${best:-1e9}))")
  done
  python3 -c "print(f'host probe ($1): 1e14 at 320x180, one thread, {1000 * $best:.1f} ms')"
}
if [ -n "$against" ]; then
  [ -x "$against" ] || { echo "bench-locations: --against needs an executable, not '$against'" >&2; exit 2; }
  views=${VIEWS:-shallow 1e14 1e50 5e113 4e533 5e227 1e1086}
  rounds=${ROUNDS:-5}
  log=$out/times
  for r in $(seq 1 "$rounds"); do
    for f in $views; do
      t="$dir/$f.toml"
      [ -f "$t" ] || continue
      view_args "$t"
      if [ $((r % 2)) = 1 ]; then order="base cand"; else order="cand base"; fi
      for who in $order; do
        b=$bin
        [ $who = base ] && b=$against
        s=$(now)
        "$b" "${args[@]}" --width 1280 --height 720 --out "$out/$f-$who.png" \
          --counts "$out/$f-$who.npy"
        echo "$r $f $who $(python3 -c "print($(now) - $s)")" >>"$log"
      done
      cmp -s "$out/$f-base.npy" "$out/$f-cand.npy" || echo "note: $f: the two builds' counts differ" >&2
    done
  done
  python3 - "$log" "$against" "$bin" <<'PY'
import sys, statistics as st
rows = [l.split() for l in open(sys.argv[1])]
t = {}
for r, f, who, s in rows:
    t.setdefault(f, {}).setdefault(r, {})[who] = float(s)
print(f"base {sys.argv[2]}  vs  candidate {sys.argv[3]}; {len({r for r, *_ in rows})} interleaved rounds")
print(f"{'view':<8} {'base s':>8} {'cand s':>8} {'base/cand':>10}  range")
for f, rounds in t.items():
    ok = [v for v in rounds.values() if len(v) == 2]
    ratio = [v['base'] / v['cand'] for v in ok]
    print(f"{f:<8} {st.median(v['base'] for v in ok):8.3f} {st.median(v['cand'] for v in ok):8.3f} "
          f"{st.median(ratio):9.3f}x  {min(ratio):.3f}-{max(ratio):.3f}")
PY
  exit 0
fi
probe before
printf '%-13s %9s %8s  %s\n' view max_iter wall "MPFR check (sample of $n pixels)"
for f in shallow 1e14 1e50 5e113 4e533 5e227 1e1086; do
  t="$dir/$f.toml"
  [ -f "$t" ] || continue
  view_args "$t"
  start=$(now)
  "$bin" "${args[@]}" --width 1280 --height 720 --out "$out/$f.png"
  wall=$(python3 -c "print(f'{$(now) - $start:.2f}')")
  verdict=skipped
  if [ "$check" != --no-check ]; then
    verdict=$("$bin" "${args[@]}" --width 1280 --height 720 --out "$out/$f.png" --check-mpfr "$n" \
      | sed -n '1s/^MPFR check //p')
  fi
  printf '%-13s %9s %7ss  %s\n' "$f" "$it" "$wall" "$verdict"
done
probe after

# Sourced by the scripts that render the standard benchmark views of benches/locations.
#
# view_args FILE: sets `args` (the view's CLI arguments: the classical Mandelbrot set,
# --scheme picard, its centre, radius = 2/zoom and max_iter, quiet) and `it` (its max_iter).
# Needs python3 (for 2/zoom at 60 digits).
view_args() {
  local t=$1 re im zoom radius c
  re=$(grep '^real' "$t" | cut -d'"' -f2)
  im=$(grep '^imag' "$t" | cut -d'"' -f2)
  zoom=$(grep '^zoom' "$t" | cut -d'"' -f2)
  it=$(grep '^iterations' "$t" | tr -dc '0-9')
  radius=$(python3 -c "from decimal import Decimal as D, getcontext as g; g().prec=60; print(D(2)/D('$zoom'))")
  case $im in -*) c="$re${im}i" ;; *) c="$re+${im}i" ;; esac
  args=(mandelbrot --scheme picard "--center=$c" --radius "$radius" --max-iter "$it" -q)
}

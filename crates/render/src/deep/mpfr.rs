//! Direct per-pixel MPFR: the ground truth (`--engine mpfr`, `--check-mpfr`), and the
//! fallback for glitches no reference can correct.

use super::*;

/// One pixel directly in MPFR at the references' precision: `(count, x at escape, steps)`.
pub(super) fn mpfr_pixel<S: Scheme>(
    p: &Prepared,
    row: u32,
    col: u32,
) -> (u32, Option<(f64, f64)>, u64) {
    let bits = p.bits;
    let off = p.offset(row, col);
    let off = Cx::new(from_fx(off.re, bits), from_fx(off.im, bits));
    let mut m = Machine::<Mpfr>::new(&p.spec.params, &p.c, &bits);
    m.set_user_bailout(
        p.spec
            .bailout
            .as_ref()
            .map(|b| Mpfr::from_decimal(b, &bits))
            .as_ref(),
    );
    if p.mandelbrot {
        let mut c = p.c.clone();
        c.add_assign(&off);
        m.set_c(&c);
        m.set_x(&p.z0);
    } else {
        let mut x = p.center.clone();
        x.add_assign(&off);
        m.set_x(&x);
    }
    for k in 0..p.spec.max_iter {
        if m.escaped() {
            return (k, Some(m.x().to_f64()), u64::from(k));
        }
        m.step::<S>();
    }
    (p.spec.max_iter, None, u64::from(p.spec.max_iter))
}

pub(super) fn mpfr_row<S: Scheme>(p: &Prepared, sp: Span) -> u64 {
    let spec = &p.spec;
    let mut m64 = f64_machine(spec, p.c_f64);
    let ln_d = (step_degree(&spec.params) as f64).ln();
    let mut steps = 0;
    for (j, (count, sm)) in sp.counts.iter_mut().zip(sp.smooth.iter_mut()).enumerate() {
        let (row, col) = (sp.row, sp.cols.at(j));
        let (k, x, s) = mpfr_pixel::<S>(p, row, col);
        steps += s;
        m64.set_c(&pixel_c(p, &p.offset(row, col)));
        *count = k;
        *sm = x.map_or(f32::NAN, |x| smooth_value::<S>(&mut m64, k, x, ln_d));
    }
    steps
}

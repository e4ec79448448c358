//! Direct per-pixel MPFR: the ground truth (`--engine mpfr`, `--check-mpfr`), and the
//! fallback for glitches no reference can correct.

use super::*;

/// One pixel computed directly in MPFR.
pub(super) struct MpfrPixel {
    pub(super) count: u32,
    /// `x` at the escape.
    pub(super) x: Option<(f64, f64)>,
    pub(super) steps: u64,
    /// The distance estimate (only when asked for; `[0, 0]` inside).
    pub(super) de: [f32; 2],
}

/// One pixel directly in MPFR at the references' precision; with `de` on dual numbers seeded
/// in the pixel's parameter (`core::dual`), the derivative that every other engine's distance
/// estimate is checked against.
pub(super) fn mpfr_pixel<S: Scheme>(p: &Prepared, row: u32, col: u32, de: bool) -> MpfrPixel {
    let bits = p.bits;
    let off = p.offset(row, col);
    let off = Cx::new(from_fx(off.re, bits), from_fx(off.im, bits));
    let (mut c, mut x) = (p.c.clone(), p.z0.clone());
    if p.mandelbrot {
        c.add_assign(&off);
    } else {
        x.clone_from(&p.center);
        x.add_assign(&off);
    }
    let bailout = p
        .spec
        .bailout
        .as_ref()
        .map(|b| Mpfr::from_decimal(b, &bits));
    if !de {
        let (count, x) = mpfr_orbit::<S, Mpfr>(p, &c, &x, bailout.as_ref());
        let x = x.map(|x| x.to_f64());
        return MpfrPixel {
            count,
            x,
            steps: u64::from(count),
            de: [0.0, 0.0],
        };
    }
    let mb = p.mandelbrot;
    let bailout = bailout.map(|b| Dual::new(b, Mpfr::zero(&bits)));
    let (count, xd) = mpfr_orbit::<S, Dual<Mpfr>>(
        p,
        &dual::seed(&c, mb),
        &dual::seed(&x, !mb),
        bailout.as_ref(),
    );
    let mut out = MpfrPixel {
        count,
        x: None,
        steps: u64::from(count),
        de: [0.0, 0.0],
    };
    if let Some(xd) = xd {
        let x = dual::value(&xd);
        // ∂x/∂(pixel) = ∂x/∂p · spacing, in MPFR (∂x/∂p alone can be far past f64's range).
        let mut d = dual::derivative(&xd);
        let h = from_fx(p.step, bits);
        d.re.mul_assign(&h);
        d.im.mul_assign(&h);
        out.x = Some(x.to_f64());
        out.de = de_vector(x.to_f64(), d.to_f64());
    }
    out
}

/// The orbit from `x` at `c` in `R` until it escapes or reaches max_iter: the count and `x`
/// at the escape.
fn mpfr_orbit<S: Scheme, R: Real<Ctx = u32>>(
    p: &Prepared,
    c: &Cx<R>,
    x: &Cx<R>,
    bailout: Option<&R>,
) -> (u32, Option<Cx<R>>) {
    let mut m = Machine::<R>::new(&p.spec.params, c, &p.bits);
    m.set_user_bailout(bailout);
    m.set_x(x);
    for k in 0..p.spec.max_iter {
        if m.escaped() {
            return (k, Some(m.x().clone()));
        }
        m.step::<S>();
    }
    (p.spec.max_iter, None)
}

pub(super) fn mpfr_row<S: Scheme>(p: &Prepared, sp: Span) -> u64 {
    let spec = &p.spec;
    let mut m64 = f64_machine(spec, p.c_f64);
    let ln_d = (step_degree(&spec.params) as f64).ln();
    let mut steps = 0;
    let de = !sp.de.is_empty();
    for (j, (count, sm)) in sp.counts.iter_mut().zip(sp.smooth.iter_mut()).enumerate() {
        let (row, col) = (sp.row, sp.cols.at(j));
        let r = mpfr_pixel::<S>(p, row, col, de);
        steps += r.steps;
        m64.set_c(&pixel_c(p, &p.offset(row, col)));
        *count = r.count;
        *sm =
            r.x.map_or(f32::NAN, |x| smooth_value::<S>(&mut m64, r.count, x, ln_d));
        if de {
            sp.de[j] = r.de;
        }
    }
    steps
}

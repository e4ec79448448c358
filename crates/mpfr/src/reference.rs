//! Reference orbits for perturbation: the MPFR orbit of one point, with every intermediate
//! stage, rounded to `f64` and to the extended-exponent [`Fx`] for the pixel loops.

use crate::Mpfr;
use jungck_core::complex::Cx;
use jungck_core::decimal::{ComplexDecimal, Decimal};
use jungck_core::perturb::RefStep;
use jungck_core::scheme::{Machine, stages};
use jungck_core::{Fx, SchemeParams};
use std::sync::atomic::{AtomicBool, Ordering};

/// Extra bits beyond what separates pixels: 53 for the `f64` deltas the orbit's rounding must
/// stay below after amplification, and guard bits.
pub const GUARD_BITS: u32 = 96;

/// The MPFR orbit of one point: `X_0 … X_L` and the stages of steps `0 … L−1`.
#[derive(Clone, Debug)]
pub struct ReferenceOrbit {
    /// `steps[k]`: `X_k` and the stages of step `k`; the last entry is `X_L` (stages zero).
    pub f64: Vec<RefStep<f64>>,
    pub fx: Vec<RefStep<Fx>>,
    /// `X_L` escaped (otherwise the orbit stopped at the requested length).
    pub escaped: bool,
    /// Precision it was computed at.
    pub bits: u32,
    /// `(s, p)` when the MPFR orbit came back exactly to `X_s` at step `s + p`. The orbit then
    /// ends there (`L = s + p`, `X_L = X_s` bit for bit): every later entry would repeat the
    /// one `p` before, so a pixel at index `L` goes on from index `s` with the same delta
    /// instead of storing max_iter entries. `p` is a whole number of rounds of the exact
    /// period, at least [`MIN_CYCLE_STEPS`] unless max_iter comes first.
    pub cycle: Option<(usize, usize)>,
}

impl ReferenceOrbit {
    /// Steps it holds (`L`).
    pub fn len(&self) -> usize {
        self.f64.len() - 1
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Where a pixel goes on at the orbit's end when it is cyclic: `s` of [`Self::cycle`].
    pub fn cycle_start(&self) -> Option<usize> {
        self.cycle.map(|(s, _)| s)
    }

    /// The orbit lasts `max_steps` steps without escaping (reaches them, or repeats first).
    pub fn lasts(&self, max_steps: u32) -> bool {
        !self.escaped && (self.cycle.is_some() || self.len() >= max_steps as usize)
    }

    /// Bytes an orbit of `steps` steps takes in memory (both roundings).
    pub fn bytes_for(steps: u64) -> u64 {
        (steps + 1)
            * (std::mem::size_of::<RefStep<f64>>() + std::mem::size_of::<RefStep<Fx>>()) as u64
    }
}

/// `Mpfr → Fx` exactly to 53 bits, at any exponent.
pub fn to_fx(v: &Mpfr) -> Fx {
    if v.0.is_zero() {
        return Fx::ZERO;
    }
    let (m, e) = v.0.to_f64_exp();
    Fx::new(m, e)
}

/// `Fx → Mpfr`, exact.
pub fn from_fx(v: Fx, bits: u32) -> Mpfr {
    let (m, e) = v.parts();
    let mut f = rug::Float::with_val(bits.max(53), m);
    if m != 0.0 {
        f <<= e;
    }
    Mpfr(f)
}

fn cx_fx(z: &Cx<Mpfr>) -> Cx<Fx> {
    Cx::new(to_fx(&z.re), to_fx(&z.im))
}

/// The orbit of `x0` under the scheme at `c`, up to `max_steps` steps or the first escaped
/// iterate, at the precision of `c`. `None` if `cancel` was raised.
pub fn reference_orbit(
    params: &SchemeParams,
    c: &Cx<Mpfr>,
    x0: &Cx<Mpfr>,
    max_steps: u32,
    bailout: Option<&Decimal>,
    cancel: Option<&AtomicBool>,
) -> Option<ReferenceOrbit> {
    reference_orbit_until(params, c, x0, max_steps, bailout, cancel, &mut |_, _| false)
}

/// [`reference_orbit`] that also stops after the step for which `stop(step k, X_{k+1})` is
/// true (a period detector watching the orbit as it is computed).
pub fn reference_orbit_until(
    params: &SchemeParams,
    c: &Cx<Mpfr>,
    x0: &Cx<Mpfr>,
    max_steps: u32,
    bailout: Option<&Decimal>,
    cancel: Option<&AtomicBool>,
    stop: &mut dyn FnMut(&RefStep<Fx>, &Cx<Fx>) -> bool,
) -> Option<ReferenceOrbit> {
    let bits = c.re.0.prec();
    let mut m = Machine::<Mpfr>::new(params, c, &bits);
    m.set_user_bailout(
        bailout
            .map(|b| <Mpfr as jungck_core::Real>::from_decimal(b, &bits))
            .as_ref(),
    );
    m.set_x(x0);
    let ns = stages(params.kind);
    let zero_f = Cx::new(0.0, 0.0);
    let zero_x = Cx::new(Fx::ZERO, Fx::ZERO);
    let cap = (max_steps as usize + 1).min(1 << 20);
    let mut f: Vec<RefStep<f64>> = Vec::with_capacity(cap);
    let mut x: Vec<RefStep<Fx>> = Vec::with_capacity(cap);
    let mut escaped = false;
    let mut stopped = false;
    let bail_f64 = m.bailout_sq().0.to_f64();
    // Brent's cycle search, exact: `X` is saved at `k = 2^j` and every later iterate compared
    // with it bit for bit. The step is a function of `X` alone (the stages and scratch are
    // recomputed from it), so once `X_k = X_{k−p}` in MPFR the rest of the orbit would repeat
    // the last `p` entries exactly: it ends there instead (see `ReferenceOrbit::cycle`).
    // Orbits attracted to a cycle (interior-centred views) reach this once they have
    // converged to the working precision; the MPFR steps to max_iter, and their memory and
    // tables, are saved.
    let mut saved: Option<(usize, Cx<Mpfr>)> = None;
    let mut cycle: Option<(usize, usize)> = None;
    for k in 0..=max_steps {
        let xk = m.x();
        let (xf, xx) = (Cx::new(xk.re.0.to_f64(), xk.im.0.to_f64()), cx_fx(xk));
        if k > 0 {
            stopped = stop(x.last().expect("k > 0"), &xx);
        }
        // (A repeating orbit has not escaped before, so it never does.)
        if k == max_steps || stopped || cycle.is_some() || escapes(&mut m, xf, bail_f64) {
            escaped =
                !stopped && cycle.is_none() && (k < max_steps || escapes(&mut m, xf, bail_f64));
            f.push(RefStep {
                x: xf,
                stages: [zero_f, zero_f],
            });
            x.push(RefStep {
                x: xx,
                stages: [zero_x, zero_x],
            });
            break;
        }
        if k % 4096 == 0 && cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            return None;
        }
        m.steps(params.kind, 1);
        let mut sf = [zero_f, zero_f];
        let mut sx = [zero_x, zero_x];
        for i in 0..ns {
            let s = m.stage(i);
            sf[i] = Cx::new(s.re.0.to_f64(), s.im.0.to_f64());
            sx[i] = cx_fx(s);
        }
        f.push(RefStep { x: xf, stages: sf });
        x.push(RefStep { x: xx, stages: sx });
        let next = k as usize + 1;
        match &saved {
            Some((s, sv)) if sv.re.0 == m.x().re.0 && sv.im.0 == m.x().im.0 => {
                cycle = Some((*s, next - s));
            }
            _ if next.is_power_of_two() => saved = Some((next, m.x().clone())),
            _ => {}
        }
    }
    if let Some((s, p)) = cycle {
        let rounds = repeats(s, p, max_steps);
        repeat_cycle(&mut f, s, p, rounds);
        repeat_cycle(&mut x, s, p, rounds);
        cycle = Some((s, p * rounds));
    }
    Some(ReferenceOrbit {
        f64: f,
        fx: x,
        escaped,
        bits,
        cycle,
    })
}

/// A repeating orbit is stored at least this many steps round: a pixel at a cyclic
/// reference's end goes on from its start `s`, and the lanes leave their hot loop to do it.
/// Around an exact period of 3 (the rate bench's interior view) with 8 lanes out of phase
/// that was nearly every step (2.4e8 instead of ~6e8 steps/s).
pub const MIN_CYCLE_STEPS: usize = 2048;

/// How many rounds of a cycle of period `p` from `s` to store: enough for
/// [`MIN_CYCLE_STEPS`], without going past `max_steps` (one round always fits: the orbit
/// came back to `X_s` within them).
fn repeats(s: usize, p: usize, max_steps: u32) -> usize {
    let room = (max_steps as usize).saturating_sub(s) / p;
    MIN_CYCLE_STEPS.div_ceil(p).min(room).max(1)
}

/// Stores `rounds` rounds of the cycle `(s, p)` that `steps` (ending at `X_{s+p} = X_s`,
/// stages zero) holds one round of. Every step is a function of `X` alone, so the copies are
/// what MPFR would compute on, bit for bit, and the last entry is `X_s` again.
fn repeat_cycle<T: Clone>(steps: &mut Vec<RefStep<T>>, s: usize, p: usize, rounds: usize) {
    if rounds <= 1 {
        return;
    }
    let last = steps.pop().expect("a cycle has steps");
    steps.reserve(p * (rounds - 1) + 1);
    for k in s + p..s + p * rounds {
        steps.push(steps[s + (k - s) % p].clone());
    }
    steps.push(last);
}

/// `m.escaped()`, decided from `xf` (`x` rounded to `f64`) wherever that is certain: the
/// rounded `|x|²` is within `2^-50` of the true one (a part too small for `f64` adds nothing
/// that matters against a bailout above `1e-200`; one too large makes it infinite), so
/// only a norm that close to the bailout (or not finite) pays for the exact test. That test is
/// two full-precision squarings per step, as much as a Picard step itself.
fn escapes(m: &mut Machine<Mpfr>, xf: Cx<f64>, bail_sq: f64) -> bool {
    const MARGIN: f64 = 1.0 / (1u64 << 40) as f64;
    let n = xf.re * xf.re + xf.im * xf.im;
    if n.is_finite() && bail_sq.is_finite() && bail_sq > 1e-200 {
        if n > bail_sq * (1.0 + MARGIN) {
            return true;
        }
        if n < bail_sq * (1.0 - MARGIN) {
            return false;
        }
    }
    m.escaped()
}

/// Bits a deep view needs: enough to resolve `2^-GUARD_BITS` of a pixel (`2·radius/height`)
/// at the scale of the centre. More digits in the centre than this do not change the image.
pub fn view_bits(center: &ComplexDecimal, radius: &Decimal, height: u32) -> u64 {
    let order = |d: &Decimal| d.order().unwrap_or(i64::MIN / 4);
    let scale = order(&center.re).max(order(&center.im)).max(0) + 1;
    let pixel = order(radius) + 1 - i64::from(height.max(1).ilog10()); // ≥ log10 of the spacing
    let decades = (scale - pixel + 1).max(1) as f64;
    (decades * std::f64::consts::LOG2_10).ceil() as u64 + u64::from(GUARD_BITS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use jungck_core::Real;

    #[test]
    fn fx_round_trips_through_mpfr_at_any_exponent() {
        let v = Mpfr::from_decimal(&"-3.25e-5000".parse().unwrap(), &200);
        let f = to_fx(&v);
        let (m, e) = f.parts();
        assert!(m < 0.0 && e < -16000);
        let back = from_fx(f, 200);
        let d = rug::Float::with_val(200, &back.0 - &v.0);
        let rel = (d / v.0.clone()).to_f64().abs();
        assert!(rel < 1e-15, "{rel}");
    }

    #[test]
    fn precision_follows_the_radius_not_the_centre_digits() {
        let c: ComplexDecimal = format!("-1.{}", "7".repeat(100_000)).parse().unwrap();
        let bits = view_bits(&c, &"1e-1000".parse().unwrap(), 720);
        assert!((3300..3500).contains(&bits), "{bits}");
        let shallow = view_bits(&"0".parse().unwrap(), &"2".parse().unwrap(), 100);
        assert!(shallow < 110, "{shallow}");
    }

    #[test]
    fn the_fast_escape_test_agrees_with_the_exact_one_at_the_bailout() {
        // Starts on the escape radius R (α = β = ½: a little above 4), above and below it by
        // far less than f64 resolves, and plain ones.
        let p = SchemeParams::jungck_ishikawa(2, "0.5", "0.5").unwrap();
        let bits = 300;
        let c = Cx::new(Mpfr::from_f64(-0.1, &bits), Mpfr::from_f64(0.0, &bits));
        let tiny = Mpfr::from_decimal(&"1e-80".parse().unwrap(), &bits);
        let radius = || {
            let m = Machine::<Mpfr>::new(&p, &c, &bits);
            Mpfr(m.bailout_sq().0.clone().sqrt())
        };
        let (mut above, mut below) = (radius(), radius());
        above.0 += &tiny.0;
        below.0 -= &tiny.0;
        let mut lengths = Vec::new();
        for x0 in [
            radius(),
            above,
            below,
            Mpfr::from_f64(5.0, &bits),
            Mpfr::from_f64(0.3, &bits),
        ] {
            let x0 = Cx::new(x0, Mpfr::from_f64(0.0, &bits));
            let mut m = Machine::<Mpfr>::new(&p, &c, &bits);
            m.set_x(&x0);
            let mut k = 0;
            while k < 40 && !m.escaped() {
                m.steps(p.kind, 1);
                k += 1;
            }
            let o = reference_orbit(&p, &c, &x0, 40, None, None).unwrap();
            assert_eq!((o.len(), o.escaped), (k, k < 40));
            lengths.push(k);
        }
        assert_eq!(lengths[1], 0, "just above the bailout escapes at once");
        assert!(lengths[0] > 0 && lengths[2] > 0, "{lengths:?}");
    }

    #[test]
    fn an_orbit_that_repeats_exactly_ends_where_it_repeats() {
        // c = i, α = β = ½: attracted to a fixed point, which the orbit reaches at 160 bits
        // within a few hundred steps; a Mann orbit at a 2-cycle of the real line too.
        let cases = [
            (
                SchemeParams::jungck_ishikawa(2, "0.5", "0.5").unwrap(),
                (0.0, 1.0),
            ),
            (
                SchemeParams::new(
                    jungck_core::SchemeKind::Mann,
                    2,
                    "0.9".parse().unwrap(),
                    "1".parse().unwrap(),
                    "1".parse().unwrap(),
                )
                .unwrap(),
                (-1.1, 0.0),
            ),
        ];
        for (p, (cr, ci)) in cases {
            let bits = 160;
            let c = Cx::new(Mpfr::from_f64(cr, &bits), Mpfr::from_f64(ci, &bits));
            let x0 = Cx::new(Mpfr::zero(&bits), Mpfr::zero(&bits));
            let o = reference_orbit(&p, &c, &x0, 3000, None, None).unwrap();
            let (s, period) = o.cycle.expect("the orbit settles on a cycle at 160 bits");
            assert!(s < 1000, "{s} {period}");
            // Stored whole rounds, at least MIN_CYCLE_STEPS (3000 steps leave room).
            assert!(period >= MIN_CYCLE_STEPS, "{s} {period}");
            let end = s + period;
            assert_eq!((o.len(), o.escaped, o.lasts(3000)), (end, false, true));
            assert_eq!(o.f64[end].x, o.f64[s].x);
            assert_eq!(o.fx[end].x, o.fx[s].x);
            // Every entry as a plain MPFR loop computes it, and that loop comes back to X_s.
            let mut m = Machine::<Mpfr>::new(&p, &c, &bits);
            m.set_x(&x0);
            let mut at_s: Option<Cx<Mpfr>> = None;
            let mut exact = None;
            for k in 0..=end {
                if k == s {
                    at_s = Some(m.x().clone());
                } else if let Some(v) = at_s.as_ref().filter(|_| exact.is_none())
                    && v.re.0 == m.x().re.0
                    && v.im.0 == m.x().im.0
                {
                    exact = Some(k - s);
                }
                let xk = m.x();
                assert_eq!(
                    o.f64[k].x,
                    Cx::new(xk.re.0.to_f64(), xk.im.0.to_f64()),
                    "{k}"
                );
                assert_eq!(o.fx[k].x, cx_fx(xk), "{k}");
                if k < end {
                    m.steps(p.kind, 1);
                    for i in 0..stages(p.kind) {
                        assert_eq!(o.fx[k].stages[i], cx_fx(m.stage(i)), "{k}");
                    }
                }
            }
            let at_s = at_s.expect("s ≤ end");
            assert!(m.x().re.0 == at_s.re.0 && m.x().im.0 == at_s.im.0);
            let exact = exact.expect("the loop comes back to X_s");
            assert_eq!(period % exact, 0, "{period} rounds of {exact}");
            assert!(period < MIN_CYCLE_STEPS + exact, "{period} {exact}");
        }
    }

    #[test]
    fn a_short_cycle_is_stored_several_rounds_but_not_past_max_iter() {
        assert_eq!(repeats(259, 3, 1_000_000), 683);
        assert_eq!(repeats(10, 4096, 1_000_000), 1);
        // Room for 30 rounds of 3 only; one round always.
        assert_eq!(repeats(10, 3, 100), 30);
        assert_eq!(repeats(10, 90, 100), 1);
        // A period-2 orbit stopped by max_iter: every entry repeats the one 2 before.
        let p = SchemeParams::new(
            jungck_core::SchemeKind::Mann,
            2,
            "0.9".parse().unwrap(),
            "1".parse().unwrap(),
            "1".parse().unwrap(),
        )
        .unwrap();
        let bits = 160;
        let c = Cx::new(Mpfr::from_f64(-1.1, &bits), Mpfr::zero(&bits));
        let x0 = Cx::new(Mpfr::zero(&bits), Mpfr::zero(&bits));
        let o = reference_orbit(&p, &c, &x0, 1100, None, None).unwrap();
        let (s, period) = o.cycle.expect("a cycle within 1100 steps");
        assert_eq!(o.len(), s + period);
        assert!(o.len() <= 1100 && o.len() + 2 > 1100, "{s} {period}");
        for k in s + 2..o.len() {
            assert_eq!(o.fx[k], o.fx[k - 2], "{k}");
            assert_eq!(o.f64[k], o.f64[k - 2], "{k}");
        }
        assert_eq!(o.fx[o.len()].x, o.fx[s].x);
        assert_eq!(o.fx[o.len()].stages, [Cx::new(Fx::ZERO, Fx::ZERO); 2]);
    }

    #[test]
    fn the_orbit_records_every_stage() {
        let p = SchemeParams::jungck_ishikawa(2, "0.5", "0.5").unwrap();
        let c = Cx::new(Mpfr::from_f64(-0.5, &128), Mpfr::from_f64(0.1, &128));
        let x0 = Cx::new(Mpfr::from_f64(0.0, &128), Mpfr::from_f64(0.0, &128));
        let o = reference_orbit(&p, &c, &x0, 50, None, None).unwrap();
        assert_eq!(o.len(), 50);
        assert!(!o.escaped);
        // Y_0 = β T(0) + (1−β)·0 = c/2.
        assert_eq!(o.f64[0].stages[0].to_f64(), (-0.25, 0.05));
        let far = Cx::new(Mpfr::from_f64(3.0, &128), Mpfr::from_f64(0.0, &128));
        let e = reference_orbit(&p, &far, &x0, 50, None, None).unwrap();
        assert!(e.escaped && e.len() < 50);
    }
}

//! The delta machine ([`DeltaMachine`]): the scheme's step program run on the deltas of every
//! register against a reference step — perturbation, for every scheme at once.

use super::*;

/// The deltas of every register against a reference step (see the module doc).
#[derive(Clone, Debug)]
pub struct DeltaMachine<R: Real> {
    pub(super) d: [Cx<R>; 5],
    pub(super) refs: RefStep<R>,
    pub(super) dc: Cx<R>,
    pub(super) n: u32,
    pub(super) weights: Weights<R>,
    pub(super) scratch: Scratch<R>,
    pub(super) u: Cx<R>,
    pub(super) acc: Cx<R>,
    pub(super) pu: Cx<R>,
    /// `w·Δc` for each weight (see [`DeltaMachine::mix`]).
    pub(super) wdc: [Cx<R>; 3],
    /// `T`'s delta into `.0` from `.1`, still to be formed from `acc` (see
    /// [`DeltaMachine::mix`]).
    pub(super) pending: Option<(Reg, Reg)>,
}

impl<R: Real> DeltaMachine<R> {
    /// `dc` is `Δc`, the pixel's offset in `c` (zero for Julia sets).
    pub fn new(params: &SchemeParams, dc: &Cx<R>, ctx: &R::Ctx) -> Self {
        let z = Cx::zero(ctx);
        let mut m = DeltaMachine {
            d: std::array::from_fn(|_| z.clone()),
            refs: RefStep {
                x: z.clone(),
                stages: [z.clone(), z.clone()],
            },
            dc: z.clone(),
            n: params.n,
            weights: Weights::new(params, ctx),
            scratch: Scratch::new(ctx),
            u: z.clone(),
            acc: z.clone(),
            pu: z.clone(),
            wdc: [z.clone(), z.clone(), z],
            pending: None,
        };
        m.set_dc(dc);
        m
    }

    #[inline(always)]
    pub fn delta(&self) -> &Cx<R> {
        &self.d[Reg::X as usize]
    }

    #[inline(always)]
    pub fn set_delta(&mut self, d: &Cx<R>) {
        self.d[Reg::X as usize].set(d);
    }

    #[inline(always)]
    pub fn dc(&self) -> &Cx<R> {
        &self.dc
    }

    /// A new pixel's `Δc` (the machine is cloned per pixel from one template).
    #[inline(always)]
    pub fn set_dc(&mut self, dc: &Cx<R>) {
        self.dc.set(dc);
        for (wdc, w) in self.wdc.iter_mut().zip(&self.weights.w) {
            wdc.assign_scaled(w, dc);
        }
    }

    /// One step `δ ← F(X_k + δ) − X_{k+1}` against reference step `r`.
    #[inline(always)]
    pub fn step<S: Scheme>(&mut self, r: &RefStep<R>) {
        self.refs.x.set(&r.x);
        for i in 0..S::STAGES {
            self.refs.stages[i].set(&r.stages[i]);
        }
        // (Always `None` between steps; saying so lets the optimiser fold every `settle`.)
        debug_assert!(self.pending.is_none());
        self.pending = None;
        S::step(self);
        self.settle();
    }

    /// Forms a pending `T` delta: `δ_dst = δ_src·acc + Δc`.
    #[inline(always)]
    pub(super) fn settle(&mut self) {
        if let Some((dst, src)) = self.pending.take() {
            let [d, s] = self
                .d
                .get_disjoint_mut([dst as usize, src as usize])
                .expect("T needs distinct registers");
            d.assign_mul(s, &self.acc);
            d.add_assign(&self.dc);
        }
    }
}

impl<R: Real> Ops for DeltaMachine<R> {
    #[inline(always)]
    fn has_jungck_s(&self) -> bool {
        self.weights.s.is_some()
    }

    #[inline(always)]
    fn swap(&mut self, a: Reg, b: Reg) {
        self.settle();
        self.d.swap(a as usize, b as usize);
    }

    /// Computes `acc` with `T(X+δ) − T(X) = δ·acc`; the delta itself is formed by the `mix`
    /// that follows, or by [`DeltaMachine::settle`] before anything else reads it.
    #[inline(always)]
    fn t(&mut self, dst: Reg, src: Reg) {
        self.settle();
        debug_assert_ne!(dst, src, "T needs distinct registers");
        let x = ref_of(&self.refs, src);
        let s = &self.d[src as usize];
        let acc = &mut self.acc;
        if self.n == 2 {
            // (X+δ)² − X² = δ·(2X + δ)
            acc.set(x);
            acc.re.mul2_assign();
            acc.im.mul2_assign();
            acc.add_assign(s);
        } else {
            // Σ_{j<n} u^j X^{n−1−j} with u = X + δ, by S_j = S_{j−1}·X + u^j.
            self.u.set(x);
            self.u.add_assign(s);
            acc.set(&self.u);
            acc.add_assign(x);
            self.pu.set(&self.u);
            for _ in 2..self.n {
                acc.mul_assign(x, &mut self.scratch);
                self.pu.mul_assign(&self.u, &mut self.scratch);
                acc.add_assign(&self.pu);
            }
        }
        self.pending = Some((dst, src));
    }

    /// `w·a + (1−w)·b` where `a` is the `T` delta just computed, `δ_src·acc + Δc`, is formed
    /// as `(w·δ_src)·acc + (w·Δc + (1−w)·δ_b)`: `w·δ_src` runs beside `acc` and the last sum
    /// off the delta's dependency chain, which is then one add, one complex product and one
    /// add per stage instead of two adds more and a scaling (multi-stage schemes are bound by
    /// that chain's latency). `a` itself is formed too, for programs that read it later; where
    /// none does, the optimiser drops it.
    #[inline(always)]
    fn mix(&mut self, dst: Reg, w: W, a: Reg, b: Reg) {
        let Some((p, src)) = self.pending.filter(|&(p, _)| p == a) else {
            self.settle();
            return mix_regs(&mut self.d, &self.weights, dst, w, a, b);
        };
        debug_assert_eq!(p, a);
        let wi = w as usize;
        self.u
            .assign_scaled(&self.weights.w[wi], &self.d[src as usize]);
        self.pu
            .assign_scaled(&self.weights.wc[wi], &self.d[b as usize]);
        self.pu.add_assign(&self.wdc[wi]);
        self.settle();
        let d = &mut self.d[dst as usize];
        d.assign_mul(&self.u, &self.acc);
        d.add_assign(&self.pu);
    }

    #[inline(always)]
    fn s_apply(&mut self, dst: Reg, src: Reg) {
        self.settle();
        let (s, _) = self.weights.s.as_ref().expect("Jungck map");
        let [d, x] = self
            .d
            .get_disjoint_mut([dst as usize, src as usize])
            .expect("S needs distinct registers");
        d.assign_mul(s, x);
    }

    #[inline(always)]
    fn s_solve(&mut self, r: Reg) {
        self.settle();
        let (_, inv) = self.weights.s.as_ref().expect("Jungck map");
        self.d[r as usize].mul_assign(inv, &mut self.scratch);
    }
}

#[inline(always)]
pub(super) fn mix_regs<R: Real>(
    regs: &mut [Cx<R>; 5],
    wt: &Weights<R>,
    dst: Reg,
    w: W,
    a: Reg,
    b: Reg,
) {
    crate::scheme::mix_registers(regs, &wt.w[w as usize], &wt.wc[w as usize], dst, a, b);
}

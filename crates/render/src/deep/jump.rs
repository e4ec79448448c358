//! The BLA jump lookup: the number types the scalar loop runs in ([`Num`]: `f64` and `Fx`),
//! [`find_jump`] (the longest jump valid at an index for a pixel's `|δ|²`), and the memos that
//! answer repeated lookups of an index ([`Memos`], [`JumpMemo`]).

use super::*;

/// The number types the pixel loop runs in.
pub(super) trait Num: Coef {
    const IS_F64: bool;
    fn steps(o: &ReferenceOrbit) -> &[RefStep<Self>];
    /// The references' starts, the critical points of the glitch test and the smallest
    /// rebased `|δ|²` per start (`RowCtx::min_f64`), in this type.
    fn points<'a>(rc: &'a RowCtx) -> (&'a [Cx<Self>], &'a [Cx<Self>], &'a [Self]);
    /// `|δ|² < r²` of a table entry.
    fn within(nd: Self, r: &Rung) -> bool;
    /// The pixel's `∂c/∂(pixel)` in this type ([`Pixel::e`], [`Pixel::e_f64`]).
    fn seed(px: &Pixel) -> Cx<Self>;
    /// The jump of an [`F64Jump`] (only `f64` deltas take them).
    #[inline(always)]
    fn apply_f64(c: &F64Jump, delta: &mut Cx<Self>, dc: &Cx<Self>) {
        let of = |z: &Cx<f64>| Cx::new(Self::from_f64(z.re, &()), Self::from_f64(z.im, &()));
        let k = &c.k;
        let k = Coefs {
            a: of(&k.a),
            b: of(&k.b),
            aa: of(&k.aa),
            ab: of(&k.ab),
            bb: of(&k.bb),
        };
        quad_step(&k, delta, dc);
    }
    /// The jump of a tree entry (`dc` is the pixel's `Δc` in this type, zero when
    /// negligible; `nd = |δ|²`).
    #[inline(always)]
    fn apply(b: &Bla, delta: &mut Cx<Self>, _dc: &Cx<Self>, dc_fx: &Cx<Fx>, nd: Self) {
        let mut d = Cx::new(delta.re.fx(), delta.im.fx());
        b.apply(&mut d, dc_fx, &nd.fx());
        *delta = Cx::new(Self::of_fx(d.re), Self::of_fx(d.im));
    }
}

impl Num for f64 {
    const IS_F64: bool = true;
    #[inline(always)]
    fn steps(o: &ReferenceOrbit) -> &[RefStep<f64>] {
        &o.f64
    }
    fn points<'a>(rc: &'a RowCtx) -> (&'a [Cx<f64>], &'a [Cx<f64>], &'a [f64]) {
        (&rc.starts_f64, &rc.crit_f64, &rc.min_f64)
    }
    #[inline(always)]
    fn within(nd: f64, r: &Rung) -> bool {
        nd < r.r2_f64
    }
    #[inline(always)]
    fn seed(px: &Pixel) -> Cx<f64> {
        px.e_f64
    }
    #[inline(always)]
    fn apply_f64(c: &F64Jump, delta: &mut Cx<f64>, dc: &Cx<f64>) {
        quad_step(&c.k, delta, dc);
    }
    #[inline(always)]
    fn apply(b: &Bla, delta: &mut Cx<f64>, dc: &Cx<f64>, dc_fx: &Cx<Fx>, nd: f64) {
        match &b.k_f64 {
            Some(k) => quad_step(k, delta, dc),
            None => {
                let mut d = Cx::new(Fx::from(delta.re), Fx::from(delta.im));
                b.apply(&mut d, dc_fx, &Fx::from(nd));
                *delta = Cx::new(d.re.to_f64(), d.im.to_f64());
            }
        }
    }
}

impl Num for Fx {
    const IS_F64: bool = false;
    #[inline(always)]
    fn steps(o: &ReferenceOrbit) -> &[RefStep<Fx>] {
        &o.fx
    }
    fn points<'a>(rc: &'a RowCtx) -> (&'a [Cx<Fx>], &'a [Cx<Fx>], &'a [Fx]) {
        (&rc.starts_fx, &rc.crit_fx, &rc.min_fx)
    }
    #[inline(always)]
    fn within(nd: Fx, r: &Rung) -> bool {
        nd < r.r2
    }
    #[inline(always)]
    fn seed(px: &Pixel) -> Cx<Fx> {
        px.e
    }
}

/// A BLA jump: a tree entry, or (for `f64` deltas) a chain to the next dip or a tree entry's
/// compact copy.
#[derive(Clone, Copy)]
pub(super) enum Jump<'a> {
    Tree(&'a Bla),
    F64(&'a F64Jump),
}

impl Jump<'_> {
    /// The steps it skips.
    #[inline(always)]
    pub(super) fn len(self) -> u32 {
        match self {
            Jump::Tree(b) => b.len,
            Jump::F64(c) => c.len,
        }
    }

    /// The jump (`core::perturb::quad_step`); the number of steps skipped.
    #[inline(always)]
    pub(super) fn apply<R: Num>(self, delta: &mut Cx<R>, dc: &Cx<R>, dc_fx: &Cx<Fx>, nd: R) -> u32 {
        match self {
            Jump::Tree(b) => R::apply(b, delta, dc, dc_fx, nd),
            Jump::F64(c) => R::apply_f64(c, delta, dc),
        }
        self.len()
    }
}

/// The derivative `deriv` of a pixel across the jump `jp`, from its delta before the jump
/// ([`quad_step_deriv`]): `dc`, `e` in the loop's type, `dc_fx`, `e_fx` the pixel's own in
/// `Fx`. A chain's coefficients are `f64`; a tree entry's derivative is taken in `Fx`, where
/// its coefficients are exact whatever their size.
#[inline(always)]
pub(super) fn jump_deriv<R: Num>(
    jp: Jump,
    delta: &Cx<R>,
    dc: &Cx<R>,
    dc_fx: &Cx<Fx>,
    deriv: &mut Cx<R>,
    e: &Cx<R>,
    e_fx: &Cx<Fx>,
) {
    match jp {
        Jump::F64(c) => {
            let of = |z: &Cx<f64>| Cx::new(R::from_f64(z.re, &()), R::from_f64(z.im, &()));
            let k = Coefs {
                a: of(&c.k.a),
                b: of(&c.k.b),
                aa: of(&c.k.aa),
                ab: of(&c.k.ab),
                bb: of(&c.k.bb),
            };
            quad_step_deriv(&k, delta, dc, deriv, e);
        }
        Jump::Tree(b) => {
            let fx = |z: &Cx<R>| Cx::new(z.re.fx(), z.im.fx());
            let mut d = fx(deriv);
            quad_step_deriv(&b.k, &fx(delta), dc_fx, &mut d, e_fx);
            *deriv = Cx::new(R::of_fx(d.re), R::of_fx(d.im));
        }
    }
}

/// The jump a delta with `|δ|² = nd` takes at reference index `m` without passing `end`: the
/// longer of the tree's entry (at odd indices) and the chain to the next dip, if either is
/// valid (`jump_guard`: see [`BlaTable::jump_guard`]). None at index 0, where a pixel has just
/// started or rebased.
#[inline(always)]
pub(super) fn find_jump<R: Num>(
    tab: &BlaTable,
    m: usize,
    end: usize,
    nd: R,
    jump_guard: f64,
) -> Option<Jump<'_>> {
    if m == 0 {
        return None;
    }
    let ok = |r: &Rung| r.x2_max < jump_guard && R::within(nd, r);
    let tree = if m & 1 == 1 {
        if R::IS_F64 {
            tab.lookup_level(m, end, ok)
        } else {
            tab.lookup_level_bisect(m, end, ok)
        }
    } else {
        None
    };
    // (`Fx` deltas are below 1e-145: they pass every dip the tree's entries cover.)
    if R::IS_F64
        && let Some(c) = tab.chain(m, end, tree.map_or(0, |l| 1 << l), ok)
    {
        return Some(Jump::F64(c));
    }
    let l = tree?;
    if R::IS_F64 {
        let c = tab.compact(l, m);
        if c.len != 0 {
            return Some(Jump::F64(c));
        }
    }
    Some(Jump::Tree(tab.entry(l, m)?))
}

/// The jump memos of the rows of one rayon job (`map_init`, all on one thread): one for the
/// scalar code (pixel starts, the same path for most pixels) and one for the lanes (jumps at
/// scattered indices), so that the lanes do not evict the path. The lanes' has 4096 slots: with 512, 1e50's lanes (a dip every ~100
/// of 86 614 indices) missed often enough that memo lookups were 10 % of its render. Larger
/// (2048 and 16 384 slots) was 4–15 % slower on every bench view: the memos left the caches.
pub(super) struct Memos<'a> {
    pub(super) scalar: JumpMemo<'a>,
    pub(super) lanes: JumpMemo<'a>,
}

impl Memos<'_> {
    pub(super) fn new() -> Self {
        Memos {
            scalar: JumpMemo::new(),
            lanes: JumpMemo::with_slots(12),
        }
    }
}

/// [`find_jump`]'s answers for `f64` deltas, remembered per index for the interval of `|δ|²`
/// in which the answer cannot change ([`BlaTable::quiet_interval`]). Pixels of one view take
/// the same jumps at the same indices, mostly (every pixel of 5e113 starts with the same ~40
/// jumps), and a lookup reads the tree's rungs, the chain's key and the jump: several cache
/// misses, where a remembered answer costs one. The answer is exactly `find_jump`'s, so the
/// counts do not change. (`Fx` deltas are looked up every time: a memo of those cost 4e533
/// more than it saved.)
///
/// Two ways per set, the most recently used first: with one, 1e50's scalar memo missed on
/// one lookup in five, half of them where neighbouring pixels at the same index wanted
/// answers for different `|δ|²` intervals and evicted each other, half on other indices.
pub(super) struct JumpMemo<'a> {
    pub(super) slots: Vec<[Option<MemoSlot<'a>>; 2]>,
}

#[derive(Clone, Copy)]
pub(super) struct MemoSlot<'a> {
    pub(super) table: *const BlaTable,
    pub(super) m: usize,
    pub(super) end: usize,
    pub(super) guard: f64,
    pub(super) lo: f64,
    pub(super) hi: f64,
    pub(super) jump: Option<Jump<'a>>,
}

impl<'a> JumpMemo<'a> {
    /// 512 slots (32 KB): the paths of one view's pixels fit, and it stays in L1/L2.
    pub(super) fn new() -> Self {
        Self::with_slots(9)
    }

    /// `2^bits` slots, in `2^(bits − 1)` sets of two (`bits ≥ 1`).
    pub(super) fn with_slots(bits: u32) -> Self {
        debug_assert!(bits >= 1);
        JumpMemo {
            slots: vec![[None; 2]; 1 << (bits - 1)],
        }
    }

    /// `find_jump(tab, m, end, nd, guard)`.
    #[inline(always)]
    pub(super) fn find<R: Num>(
        &mut self,
        tab: &'a BlaTable,
        m: usize,
        end: usize,
        nd: R,
        guard: f64,
    ) -> Option<Jump<'a>> {
        if !R::IS_F64 {
            return find_jump(tab, m, end, nd, guard);
        }
        let x = nd.to_f64();
        // (Tree starts are `1 + i·2^j`: their low bits alike, hence the multiplicative hash.)
        let h = ((m as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 32) as usize;
        let mask = self.slots.len() - 1;
        let set = &mut self.slots[h & mask];
        let fits = |s: &Option<MemoSlot>| {
            s.as_ref().is_some_and(|s| {
                s.m == m
                    && s.end == end
                    && s.guard == guard
                    && std::ptr::eq(s.table, tab)
                    && s.lo <= x
                    && x < s.hi
            })
        };
        if fits(&set[0]) {
            return set[0].and_then(|s| s.jump);
        }
        if fits(&set[1]) {
            set.swap(0, 1);
            return set[0].and_then(|s| s.jump);
        }
        let jump = find_jump(tab, m, end, nd, guard);
        if x.is_finite() {
            let (lo, hi) = tab.quiet_interval(m, x);
            set[1] = set[0];
            set[0] = Some(MemoSlot {
                table: tab,
                m,
                end,
                guard,
                lo,
                hi,
                jump,
            });
        }
        jump
    }
}

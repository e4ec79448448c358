//! The BLA table of one reference ([`BlaTable`]): a tree of merged approximations aligned to
//! index 1, built in parallel, with its per-start [`Rung`] array for lookups, an `f64` copy of
//! each entry ([`F64Jump`]) and the chains from every index to the next dip.

use super::*;

/// What a BLA table is built for.
#[derive(Clone, Copy, Debug)]
pub struct BlaSettings {
    /// Relative size of the neglected terms per `T` (`2^-40` by default, see math.md §8).
    pub epsilon: f64,
    /// The largest `|Δc|` of the image (zero for Julia sets).
    pub dc_max: Fx,
    pub mandelbrot: bool,
}

/// The single-step approximation at every reference step, then merged pairwise into levels:
/// `levels[0][m]` is step `m`, and `levels[j][i]` (`j ≥ 1`) covers steps
/// `1 + i·2^j .. 1 + (i+1)·2^j`. The merged levels are aligned to index 1, not 0: a pixel
/// always starts (and rebases) at index 0, whose step is done exactly (for `z^n + c` its
/// radius is 0: `X_0 = 0`), and at index 1 it finds the longest entries of the tree. Aligned
/// to 0, index 1 held only a single step, and every pass through the reference climbed
/// 2, 4, 8, … — a dozen jumps on the `1e50` view where one does.
#[derive(Clone, Debug)]
pub struct BlaTable {
    /// (Read through [`BlaTable::entry`], which knows the alignment.)
    pub(super) levels: Vec<Vec<Bla>>,
    /// What the lookup tests, grouped by start index: for every odd `m` the rungs of the
    /// entries starting there, levels `1 ..= top(m)` in order (see [`BlaTable::rungs_at`]).
    /// One lookup reads one or two cache lines here, then the one entry it takes; climbing the
    /// levels themselves touched a line per level in tables of tens of MB (a quarter of the
    /// scalar pixel time went to those misses on the `1e50` view).
    pub(super) rungs: Vec<Rung>,
    /// `chains[m]` covers the steps from `m` up to (not including) the next *dip*, a step whose single-step radius is below [`DIP_RATIO`] of both its
    /// neighbours'. Dips are where `X` comes close to a point that makes the step nonlinear
    /// (for `z² + c`, near-returns to 0): a tree entry's radius is capped by every dip it
    /// covers, so a pixel whose delta is too large to pass a dip stopped before each one and
    /// climbed the tree's aligned levels again after it, several jumps per stretch between
    /// dips. A chain is one jump from wherever the pixel is to the next dip (the `1e50` view:
    /// dips every 112 steps, 4.7 tree jumps between two of them).
    pub(super) chains: Vec<F64Jump>,
    /// The chains' lengths (0 where a chain's coefficients overflow `f64`), apart: most lookups need only this to see that the tree's entry
    /// is longer, and 4 bytes per index stay in cache where the keys do not.
    pub(super) chain_lens: Vec<u32>,
    /// What the lookup of `chains[m]` tests, one cache line per index.
    pub(super) chain_keys: Vec<ChainKey>,
    /// `compact[l][i]`: `levels[l][i]` as an [`F64Jump`] (level 0 is empty: single steps are
    /// never looked up).
    pub(super) compact: Vec<Vec<F64Jump>>,
}

/// A jump over `len` steps with `f64` coefficients: a chain (chains serve `f64` deltas only),
/// or the compact copy of a tree entry that `f64` deltas read instead of the entry. 88 bytes
/// where a [`Bla`] takes over three times that: a jump on the `1e50` view is bound by the
/// latency of these reads (`len` 0: the coefficients do not fit `f64`).
#[derive(Clone, Copy, Debug)]
pub struct F64Jump {
    pub k: Coefs<f64>,
    pub len: u32,
}

impl F64Jump {
    pub(super) fn of(b: &Bla) -> F64Jump {
        let z = Cx::new(0.0, 0.0);
        match b.k_f64 {
            Some(k) => F64Jump { k, len: b.len },
            None => F64Jump {
                k: Coefs {
                    a: z,
                    b: z,
                    aa: z,
                    ab: z,
                    bb: z,
                },
                len: 0,
            },
        }
    }
}

/// A chain's rung, and the radius of the chain followed by its dip's step: a delta
/// within that can pass the dip, and is better served by the tree's longer entries (chains
/// from dip to dip would take it a stretch at a time).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub(super) struct ChainKey {
    pub(super) rung: Rung,
    pub(super) pass_r2_f64: f64,
    pub(super) pass_r2: Fx,
}

/// A step whose radius is below this fraction of both neighbours' is a dip: chains end there.
pub const DIP_RATIO: f64 = 1.0 / 16.0;

/// The part of an entry a lookup tests: its radius squared (in `f64`, 0 where that
/// underflows, and in `Fx`) and [`Bla::x2_max`].
#[derive(Clone, Copy, Debug)]
pub struct Rung {
    pub r2_f64: f64,
    pub x2_max: f64,
    pub r2: Fx,
}

impl Rung {
    pub(super) const NEVER: Rung = Rung {
        r2_f64: 0.0,
        x2_max: f64::INFINITY,
        r2: Fx::ZERO,
    };

    pub(super) fn of(b: &Bla) -> Rung {
        Rung::of_radius(b.r, b.r2_f64, b.x2_max)
    }

    /// The rung of an entry of radius `r` (`r2_f64`: its [`Bla::r2_f64`]).
    pub(super) fn of_radius(r: Fx, r2_f64: f64, x2_max: f64) -> Rung {
        let mut r2 = r;
        r2.mul_assign(&r);
        Rung { r2_f64, x2_max, r2 }
    }
}

impl BlaTable {
    /// Bytes a table for `steps` reference steps takes at its peak, while it is built: about
    /// two tree entries and one tree rung and compact copy per step, one chain with its key and
    /// length, and the single steps' bounds, which the build keeps until the chains are made.
    pub fn bytes_for(steps: u64) -> u64 {
        let per_step = size_of::<Built>()
            + 2 * size_of::<Bla>()
            + size_of::<Rung>()
            + 2 * size_of::<F64Jump>()
            + size_of::<ChainKey>()
            + 4;
        steps * per_step as u64
    }

    /// Builds the table for the reference steps `refs` (all of them: the last one's `X` is the
    /// end of the orbit and has no step).
    pub fn build(params: &SchemeParams, refs: &[RefStep<Fx>], set: &BlaSettings) -> BlaTable {
        let steps = refs.len().saturating_sub(1);
        let single = Self::singles(params, &refs[..steps], set);
        let merge = |prev: &[Built]| -> Vec<Built> {
            prev.par_chunks_exact(2)
                .map(|p| p[0].then(&p[1], set.dc_max))
                .collect()
        };
        let stored = |level: &[Built]| -> Vec<Bla> {
            level.par_iter().map(|b| b.stored(set.dc_max)).collect()
        };
        // Each merged level keeps its bounds only until the level above is built; the single
        // steps keep theirs for the chains, and are stored last.
        let mut levels = vec![Vec::new()];
        // Level 1 pairs the steps from index 1 on (see the type's doc).
        let mut next = merge(single.get(1..).unwrap_or(&[]));
        while !next.is_empty() {
            let above = merge(&next);
            levels.push(stored(&next));
            next = above;
        }
        // Chains stretch by stretch, each kept only as its compact jumps and lookup keys.
        let (chains, chain_keys): (Vec<Vec<F64Jump>>, Vec<Vec<ChainKey>>) =
            Self::stretches(&single)
                .into_par_iter()
                .map(|(from, to)| {
                    let built = Self::stretch_chains(&single[from..to], set.dc_max);
                    let key = |c: &Built| {
                        let pass = match single.get(to) {
                            Some(dip) => c.then_rung(dip, set.dc_max),
                            None => Rung::NEVER,
                        };
                        ChainKey {
                            rung: Rung::of(&c.bla),
                            pass_r2_f64: pass.r2_f64,
                            pass_r2: pass.r2,
                        }
                    };
                    let jumps = built.iter().map(|c| F64Jump::of(&c.bla)).collect();
                    (jumps, built.iter().map(key).collect())
                })
                .unzip();
        let (chains, chain_keys) = (chains.concat(), chain_keys.concat());
        levels[0] = stored(&single);
        drop(single);
        let top = levels.len().saturating_sub(1);
        let mut rungs = Vec::new();
        for m in (1..steps).step_by(2) {
            debug_assert_eq!(rungs.len(), Self::rung_offset(m, top));
            // (An entry that would run past the end does not exist; its rung never passes.)
            rungs.extend(
                (1..=Self::top_at(m, top)).map(|j| match levels[j].get((m - 1) >> j) {
                    Some(b) => Rung::of(b),
                    None => Rung::NEVER,
                }),
            );
        }
        let compact = levels
            .iter()
            .enumerate()
            .map(|(l, level)| match l {
                0 => Vec::new(),
                _ => level.par_iter().map(F64Jump::of).collect(),
            })
            .collect();
        BlaTable {
            levels,
            rungs,
            chain_lens: chains.iter().map(|c| c.len).collect(),
            chains,
            chain_keys,
            compact,
        }
    }

    /// The single-step entries of the reference steps `refs`, with their bounds.
    pub(super) fn singles(
        params: &SchemeParams,
        refs: &[RefStep<Fx>],
        set: &BlaSettings,
    ) -> Vec<Built> {
        struct Level0<'a>(&'a SchemeParams, &'a [RefStep<Fx>], &'a BlaSettings);
        impl WithScheme for Level0<'_> {
            type Output = Vec<Built>;
            fn run<S: Scheme>(self) -> Vec<Built> {
                let (p, refs, set) = (self.0, self.1, self.2);
                let weights = Weights::<Fx>::new(p, &());
                let acc = set.epsilon / f64::from(p.n - 1);
                let mut kappa = BLA_KAPPA;
                if p.n >= 3 {
                    let cubic = (6.0 * set.epsilon / f64::from((p.n - 1) * (p.n - 2))).sqrt();
                    kappa = kappa.min(cubic);
                }
                refs.par_iter()
                    .map(|r| {
                        let z = Cx::zero(&());
                        let mut m = QuadMachine {
                            c: [[z; 5]; 5],
                            refs: r,
                            n: p.n,
                            weights: weights.clone(),
                            acc: Fx::from(acc),
                            kappa: Fx::from(kappa),
                            mandelbrot: set.mandelbrot,
                            valid: Validity::NONE,
                        };
                        m.c[CA][Reg::X as usize] = Cx::from_f64(1.0, 0.0, &());
                        S::step(&mut m);
                        let (xr, xi) = r.x.to_f64();
                        let valid = m.valid;
                        Built {
                            bla: Bla::new(
                                m.coefs(Reg::X),
                                valid.radius(set.dc_max),
                                1,
                                xr * xr + xi * xi,
                            ),
                            valid,
                        }
                    })
                    .collect()
            }
        }
        dispatch(params.kind, Level0(params, refs, set))
    }

    /// Whether step `q` of `single` (the level-0 entries) is a dip (see [`BlaTable::chains`]).
    pub(super) fn is_dip(single: &[Built], q: usize) -> bool {
        let theta = Fx::from(DIP_RATIO);
        let lower = |i: usize| {
            let mut t = single[i].bla.r;
            t.mul_assign(&theta);
            single[q].bla.r < t
        };
        q >= 1 && q + 1 < single.len() && lower(q - 1) && lower(q + 1)
    }

    /// Every chain of the single steps `single`, as [`BlaTable::build`] makes them stretch by
    /// stretch (there each stretch's chains are kept only as compact jumps and keys).
    #[cfg(test)]
    pub(super) fn chains(single: &[Built], dc_max: Fx) -> Vec<Built> {
        let stretches: Vec<Vec<Built>> = Self::stretches(single)
            .into_iter()
            .map(|(from, to)| Self::stretch_chains(&single[from..to], dc_max))
            .collect();
        stretches.concat()
    }

    /// The stretches `from..to` between dips (each dip starts one).
    pub(super) fn stretches(single: &[Built]) -> Vec<(usize, usize)> {
        let mut starts: Vec<usize> = (1..single.len())
            .filter(|&q| Self::is_dip(single, q))
            .collect();
        starts.insert(0, 0);
        starts.push(single.len());
        starts.windows(2).map(|w| (w[0], w[1])).collect()
    }

    /// The chains of one stretch between dips, built from its end: the chain at `m` is step
    /// `m` alone before the dip, else step `m` followed by the chain at `m + 1`. The
    /// stretches do not depend on each other, so they are built in parallel.
    pub(super) fn stretch_chains(part: &[Built], dc_max: Fx) -> Vec<Built> {
        let mut chains = part.to_vec();
        for m in (0..part.len().saturating_sub(1)).rev() {
            chains[m] = part[m].then(&chains[m + 1], dc_max);
        }
        chains
    }

    /// The chain that starts at reference index `m ≥ 1` if it is at least two steps and more
    /// than `longer_than` long, ends by index `end`, is `within` its rung and the delta could
    /// not pass its dip.
    #[inline(always)]
    pub fn chain(
        &self,
        m: usize,
        end: usize,
        longer_than: u32,
        within: impl Fn(&Rung) -> bool,
    ) -> Option<&F64Jump> {
        let len = *self.chain_lens.get(m)?;
        if m == 0 || len < 2 || len <= longer_than || m + len as usize > end {
            return None;
        }
        let k = &self.chain_keys[m];
        let pass = Rung {
            r2_f64: k.pass_r2_f64,
            x2_max: k.rung.x2_max,
            r2: k.pass_r2,
        };
        (within(&k.rung) && !within(&pass)).then(|| &self.chains[m])
    }

    /// The chain's `r²` in `f64` at `m` if it is at least `min_len` steps long, else 0.
    pub fn chain_r2(&self, m: usize, min_len: u32) -> f64 {
        match self.chain_lens.get(m) {
            Some(&len) if m >= 1 && len >= min_len => self.chain_keys[m].rung.r2_f64,
            _ => 0.0,
        }
    }

    /// The highest level with an entry starting at odd `m` when levels go up to `top`:
    /// `min(v₂(m − 1), top)`, all of them at index 1.
    #[inline(always)]
    pub(super) fn top_at(m: usize, top: usize) -> usize {
        ((m - 1).trailing_zeros() as usize).min(top)
    }

    /// Where the rungs of start `m` (odd) begin when levels go up to `top`. Start 1 has `top`
    /// of them, start `2i + 1` (`i ≥ 1`) has `min(1 + v₂(i), top)`, and
    /// `Σ_{1≤i≤q} min(1 + v₂(i), top) = Σ_{k<top} ⌊q/2^k⌋ = (2q − popcount q) − (2(q≫top) −
    /// popcount(q≫top))`.
    #[inline(always)]
    pub(super) fn rung_offset(m: usize, top: usize) -> usize {
        if m == 1 {
            return 0;
        }
        let q = (m - 1) / 2 - 1;
        let all = |q: usize| 2 * q - q.count_ones() as usize;
        top + all(q)
            - if top < usize::BITS as usize {
                all(q >> top)
            } else {
                0
            }
    }

    /// The rungs of the entries that start at `m`: levels `1 ..= min(v₂(m − 1), top)` for odd
    /// `m`, none for even `m`.
    #[inline(always)]
    pub fn rungs_at(&self, m: usize) -> &[Rung] {
        if m & 1 == 0 || self.levels.len() < 2 {
            return &[];
        }
        let top = self.levels.len() - 1;
        let off = Self::rung_offset(m, top);
        self.rungs
            .get(off..off + Self::top_at(m, top))
            .unwrap_or(&[])
    }

    /// The interval `[lo, hi)` of `f64` `|δ|²` around `nd` that holds no radius a lookup at `m`
    /// compares `|δ|²` with (the tree's rungs, the chain's and its pass's): the lookup's
    /// answer is the same for every `|δ|²` in it. The rungs count up to the first one `nd`
    /// fails: the tree's scan stops there (or lower) for every `|δ|²` of the interval, so
    /// the rungs above never decide, and are not read.
    pub fn quiet_interval(&self, m: usize, nd: f64) -> (f64, f64) {
        let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
        let mut see = |r: f64| {
            if r <= nd {
                lo = lo.max(r);
                true
            } else {
                hi = hi.min(r);
                false
            }
        };
        for r in self.rungs_at(m) {
            if see(r.r2_f64) {
                break;
            }
        }
        if let Some(k) = self.chain_keys.get(m) {
            see(k.rung.r2_f64);
            see(k.pass_r2_f64);
        }
        (lo, hi)
    }

    /// The tree's entry of `level ≥ 1` that starts at `m`: there is one where `m − 1` is a
    /// multiple of `2^level` and the orbit is long enough for it.
    #[inline(always)]
    pub fn entry(&self, level: usize, m: usize) -> Option<&Bla> {
        debug_assert!(level >= 1);
        if m == 0 || !(m - 1).is_multiple_of(1 << level) {
            return None;
        }
        self.levels.get(level)?.get((m - 1) >> level)
    }

    /// The bound on an entry's [`Bla::x2_max`] below which a jump cannot skip an escape, for
    /// a pixel whose squared escape radius is `bail_sq` (with a margin for the rounding of the
    /// stored `|X|²`).
    pub fn jump_guard(bail_sq: f64, epsilon: f64) -> f64 {
        // (κ from the radius, plus 3ε for the terms the approximation neglects.)
        bail_sq / ((1.0 + BLA_KAPPA + 3.0 * epsilon).powi(2) * (1.0 + 1e-9))
    }

    /// The level of the longest entry that starts at reference index `m`, ends by index `end`
    /// and is valid (`within` its rung: `|δ| < r`, and no escape skipped); the entry is
    /// [`BlaTable::entry`]`(level, m)`, `2^level` steps long, and `f64` deltas read its
    /// [`BlaTable::compact`] copy. A merged entry's radius is at most its first half's, so the
    /// search climbs from level 1 and stops at the first level that fails. Level 0 is never
    /// used: a single step is done exactly instead.
    #[inline(always)]
    pub fn lookup_level(
        &self,
        m: usize,
        end: usize,
        within: impl Fn(&Rung) -> bool,
    ) -> Option<usize> {
        let mut found = 0;
        for (i, r) in self.rungs_at(m).iter().enumerate() {
            if m + (2 << i) > end || !within(r) {
                break;
            }
            found = i + 1;
        }
        (found > 0).then_some(found)
    }

    /// [`Self::lookup_level`]'s answer by bisection, in about `log2` of the rungs' count
    /// tests instead of one per level climbed. The same answer: the test holds up to some
    /// level and fails above it, since a merged entry's radius is at most its first half's,
    /// its `x2_max` at least its first half's, and a longer entry only comes nearer `end`.
    /// For `Fx` deltas, whose jumps climb ten levels and more (4e533: 1 745 steps on
    /// average) and are not memoised.
    #[inline(always)]
    pub fn lookup_level_bisect(
        &self,
        m: usize,
        end: usize,
        within: impl Fn(&Rung) -> bool,
    ) -> Option<usize> {
        let rungs = self.rungs_at(m);
        let pass = |i: usize| m + (2 << i) <= end && within(&rungs[i]);
        let (mut lo, mut hi) = (0, rungs.len());
        while lo < hi {
            let mid = (lo + hi) / 2;
            if pass(mid) {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        (lo > 0).then_some(lo)
    }

    /// The entry at `m` of `level ≥ 1` as an [`F64Jump`] (`len` 0 where it does not fit `f64`).
    #[inline(always)]
    pub fn compact(&self, level: usize, m: usize) -> &F64Jump {
        &self.compact[level][(m - 1) >> level]
    }
}

//! The paper's Mamdani fuzzy inference for the regen ratio (Sec. III-C, Table I).
//!
//! Inputs: front braking force (N, universe 0..2000), SOC (0..1) and speed (universe 0..500).
//! Memberships are generalised bells gbell(x; a, b, c) = 1 / (1 + |(x − c)/a|^(2b)) with the
//! report appendix's parameters. Output: eleven sets MF0…MF10 centred at 0, 0.1, …, 1.0; their
//! shape is not printed (the paper's Fig. 10(d) is a picture), so we use triangles of half-width
//! 0.1. AND is min, implication min, aggregation max, defuzzification the centroid.
//!
//! Choices the sources leave open, made here:
//! - Speed is in km/h. The L and H sets cross at 32; in m/s that is 115 km/h and the whole urban
//!   cycle (≤ 50 km/h) would sit in "Low", so the high-speed half of Table I could never fire on the
//!   cycle the paper evaluates, while its Fig. 16 says higher speed gives more regen.
//! - The outer sets have open shoulders: L is 1 below its centre, H is 1 above. The bells leave
//!   gaps (SOC above 0.9 barely belongs to any set); with shoulders every input fires some rule.
//! - If the aggregate has (numerically) no area, the ratio is 0: no regen, friction takes all.
//! - The rules' right half (high speed) is printed with repeated antecedents; we read its MF
//!   column in the left half's antecedent order (docs/reference/plant-data.md §8): our reconstruction.
//!
//! What the report's sets do to the centroid: the SOC bells overlap heavily (at the L centre, 0.1,
//! the M bell is still 0.16; at the H centre, 0.85, it is 0.25), so at a rule's own centres its
//! neighbours in SOC still fire and pull the centroid. With every antecedent at its centre the
//! ratio is 0.26 for MF2 (L,L,L), 0.18 for MF0 (L,L,H), 0.32 for MF1 (H,H,H) and 0.96 for MF10
//! (H,M,L): the centroid compresses the paper's 0..1 output towards the middle. A rule's own output
//! is what the aggregate peaks at (its mean of maxima), which the tests pin.

/// Generalised bell membership function.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bell {
    /// Half-width.
    pub a: f32,
    /// Slope.
    pub b: f32,
    /// Centre.
    pub c: f32,
}

fn powi(mut base: f32, mut exp: u32) -> f32 {
    let mut acc = 1.0f32;
    while exp > 0 {
        if exp & 1 == 1 {
            acc *= base;
        }
        base *= base;
        exp >>= 1;
    }
    acc
}

/// Which side of the universe a set opens towards.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Shoulder {
    Low,
    None,
    High,
}

impl Bell {
    /// gbell(x).
    pub fn eval(&self, x: f32) -> f32 {
        let u = libm::fabsf((x - self.c) / self.a);
        let e = 2.0 * self.b;
        // Every exponent of the report's sets is whole (3, 4, 6, 20, 60): square-and-multiply is
        // exact and much cheaper than a software powf on a microcontroller.
        let whole = (1.0..=64.0).contains(&e) && (e as u32) as f32 == e;
        let p = if whole { powi(u, e as u32) } else { libm::powf(u, e) };
        1.0 / (1.0 + p)
    }

    fn eval_shouldered(&self, x: f32, s: Shoulder) -> f32 {
        match s {
            Shoulder::Low if x <= self.c => 1.0,
            Shoulder::High if x >= self.c => 1.0,
            _ => self.eval(x),
        }
    }
}

/// Linguistic levels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    /// Low.
    L,
    /// Medium.
    M,
    /// High.
    H,
}

/// Front braking force sets (report appendix): L (250, 3, 400), M (200, 2, 850), H (150, 2, 1500).
pub const FORCE: [Bell; 3] =
    [Bell { a: 250.0, b: 3.0, c: 400.0 }, Bell { a: 200.0, b: 2.0, c: 850.0 }, Bell { a: 150.0, b: 2.0, c: 1500.0 }];
/// SOC sets: L (0.02, 2, 0.1), M (0.35, 10, 0.48), H (0.02, 2, 0.85).
pub const SOC: [Bell; 3] =
    [Bell { a: 0.02, b: 2.0, c: 0.1 }, Bell { a: 0.35, b: 10.0, c: 0.48 }, Bell { a: 0.02, b: 2.0, c: 0.85 }];
/// Speed sets (km/h): L (20, 1.5, 12), H (300, 30, 332).
pub const SPEED: [Bell; 2] = [Bell { a: 20.0, b: 1.5, c: 12.0 }, Bell { a: 300.0, b: 30.0, c: 332.0 }];

/// One rule: (speed, SOC, front force) → output set index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rule {
    /// Speed level (L or H).
    pub speed: Level,
    /// SOC level.
    pub soc: Level,
    /// Front braking force level.
    pub force: Level,
    /// Output set MF0..MF10.
    pub output: u8,
}

const fn r(speed: Level, soc: Level, force: Level, output: u8) -> Rule {
    Rule { speed, soc, force, output }
}

use Level::{H, L, M};

/// Table I: the printed low-speed half, and the high-speed half as reconstructed.
pub const RULES: [Rule; 18] = [
    r(L, L, L, 2),
    r(L, L, M, 1),
    r(L, L, H, 0),
    r(L, M, L, 4),
    r(L, M, M, 2),
    r(L, M, H, 3),
    r(L, H, L, 3),
    r(L, H, M, 1),
    r(L, H, H, 2),
    r(H, L, L, 5),
    r(H, L, M, 5),
    r(H, L, H, 4),
    r(H, M, L, 10),
    r(H, M, M, 9),
    r(H, M, H, 8),
    r(H, H, L, 5),
    r(H, H, M, 3),
    r(H, H, H, 1),
];

/// Samples of the output universe for the centroid.
const SAMPLES: usize = 201;
/// Samples per output set (the sets are 0.1 apart).
const PER_SET: usize = (SAMPLES - 1) / 10;
/// A set's triangle at `d` samples from its centre, d < PER_SET: (PER_SET − d) / PER_SET.
const TRIANGLE: [f32; PER_SET] = {
    let mut t = [0.0f32; PER_SET];
    let mut d = 0;
    while d < PER_SET {
        t[d] = (PER_SET - d) as f32 / PER_SET as f32;
        d += 1;
    }
    t
};

/// The output universe's sample points, y_i = i / 200, computed once: const evaluation rounds each
/// division as the FPU does (IEEE 754, to nearest), so the table holds the very values the loop
/// used to divide out, 201 VDIV.F32 of 14 cycles each on a Cortex-M4F, every inference.
const Y: [f32; SAMPLES] = {
    let mut t = [0.0f32; SAMPLES];
    let mut i = 0;
    while i < SAMPLES {
        t[i] = i as f32 / (SAMPLES - 1) as f32;
        i += 1;
    }
    t
};

const fn idx(level: Level) -> usize {
    match level {
        Level::L => 0,
        Level::M => 1,
        Level::H => 2,
    }
}

/// [`RULES`] as indices: (speed, SOC, force) memberships of each rule, decoded once.
const RULE_INDICES: [[u8; 3]; 18] = {
    let mut t = [[0u8; 3]; 18];
    let mut i = 0;
    while i < 18 {
        let r = RULES[i];
        t[i] = [if matches!(r.speed, Level::L) { 0 } else { 1 }, idx(r.soc) as u8, idx(r.force) as u8];
        i += 1;
    }
    t
};

/// Triangular output set k (centre k/10, half-width 0.1).
pub fn output_membership(k: u8, y: f32) -> f32 {
    (1.0 - libm::fabsf(y - f32::from(k) * 0.1) / 0.1).max(0.0)
}

/// The aggregated (max of min-clipped) output membership at `y` for given rule strengths.
pub fn aggregate(strengths: &[f32; 18], y: f32) -> f32 {
    aggregate_sets(&set_strengths(strengths), y)
}

/// Strength of each output set MF0..MF10: rules sharing a set combine by max (Mamdani), so the
/// aggregate needs 11 clipped sets, not 18 clipped rules.
fn set_strengths(strengths: &[f32; 18]) -> [f32; 11] {
    let mut sets = [0.0f32; 11];
    for (w, rule) in strengths.iter().zip(RULES.iter()) {
        let k = usize::from(rule.output);
        sets[k] = greater(sets[k], *w);
    }
    sets
}

/// min(a, b) as one comparison: f32::min's NaN handling costs a Cortex-M4F eight more
/// instructions, and no value it sees here is NaN (the inputs are cleaned, a bell is 1/(1 + p)
/// with p ≥ 0 or +∞). For equal values it returns `a`, as f32::min returns one of two equal
/// values; none of them is −0.0, so which is the same bits.
fn lesser(a: f32, b: f32) -> f32 {
    if b < a { b } else { a }
}

/// max(a, b) as one comparison (see [`lesser`]): f32::max's result for every non-NaN `a`, NaN
/// `b` included (both return `a`).
fn greater(a: f32, b: f32) -> f32 {
    if b > a { b } else { a }
}

/// The aggregate at `y` from set strengths: a triangle of half-width 0.1 centred at k/10 is zero
/// outside [k − 1, k + 1]/10, so only the sets around `y` can contribute; one more on each side
/// covers rounding at the boundaries (0.9 × 10 is 9.0 in f32, yet MF8 is 3.6e-7 there).
fn aggregate_sets(sets: &[f32; 11], y: f32) -> f32 {
    let mid = libm::floorf(y * 10.0).clamp(0.0, 10.0) as usize;
    let mut agg = 0.0f32;
    let first = mid.saturating_sub(1);
    for (k, w) in sets.iter().enumerate().take((mid + 2).min(10) + 1).skip(first) {
        agg = agg.max(w.min(output_membership(k as u8, y)));
    }
    agg
}

/// Result of one inference, with the firing strength of every rule (for tests and observability).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inference {
    /// Regen ratio 0..1.
    pub ratio: f32,
    /// Firing strength of each rule of [`RULES`].
    pub strengths: [f32; 18],
}

/// Memberships of a front braking force (N) in L, M, H as the inference uses them (L and H open).
pub fn force_memberships(f: f32) -> [f32; 3] {
    [
        FORCE[0].eval_shouldered(f, Shoulder::Low),
        FORCE[1].eval_shouldered(f, Shoulder::None),
        FORCE[2].eval_shouldered(f, Shoulder::High),
    ]
}

/// Memberships of an SOC in L, M, H as the inference uses them (L and H open).
pub fn soc_memberships(s: f32) -> [f32; 3] {
    [
        SOC[0].eval_shouldered(s, Shoulder::Low),
        SOC[1].eval_shouldered(s, Shoulder::None),
        SOC[2].eval_shouldered(s, Shoulder::High),
    ]
}

/// Memberships of a speed (km/h) in L, H as the inference uses them (both open).
pub fn speed_memberships(v: f32) -> [f32; 2] {
    [SPEED[0].eval_shouldered(v, Shoulder::Low), SPEED[1].eval_shouldered(v, Shoulder::High)]
}

/// Runs the inference. Non-finite inputs are treated as the universe's lower bound (no regen
/// unless SOC and force say otherwise), so the ratio is always finite and in [0, 1].
pub fn infer(front_force_n: f32, soc: f32, speed_kph: f32) -> Inference {
    let clean = |x: f32, lo: f32, hi: f32| if x.is_finite() { x.clamp(lo, hi) } else { lo };
    let f = clean(front_force_n, 0.0, 2000.0);
    let s = clean(soc, 0.0, 1.0);
    let v = clean(speed_kph, 0.0, 500.0);
    let mu_f = force_memberships(f);
    let mu_s = soc_memberships(s);
    let mu_v = speed_memberships(v);
    let mut strengths = [0.0f32; 18];
    // Padded to four, so that an index masked to two bits needs no bounds check.
    let (mu_s, mu_f) = ([mu_s[0], mu_s[1], mu_s[2], 0.0], [mu_f[0], mu_f[1], mu_f[2], 0.0]);
    for (w, &[v, s, f]) in strengths.iter_mut().zip(RULE_INDICES.iter()) {
        *w = lesser(lesser(mu_v[usize::from(v & 1)], mu_s[usize::from(s & 3)]), mu_f[usize::from(f & 3)]);
    }
    let ratio = centroid_of_sets(&set_strengths(&strengths));
    Inference { ratio, strengths }
}

/// The first `r` in 1..=20 for which `pred` holds, 20 if none does (at 20 it is taken to hold),
/// from a guess: `pred` must be false then true over 1..20. Exact whatever the guess (the walk
/// stops where `pred` switches); a good guess makes it one or two evaluations.
fn first_from(guess: usize, pred: impl Fn(usize) -> bool) -> usize {
    let mut r = guess.clamp(1, PER_SET);
    while r > 1 && pred(r - 1) {
        r -= 1;
    }
    while r < PER_SET && !pred(r) {
        r += 1;
    }
    r
}

/// A sample index near `x` samples, for [`first_from`] (any value is safe: it is clamped).
fn near(x: f32) -> usize {
    if x > 0.0 { x as usize } else { 0 }
}

/// The centroid of the aggregated output for set strengths MF0..MF10.
fn centroid_of_sets(sets: &[f32; 11]) -> f32 {
    // Centroid on the sample grid y = i / 200: set k's triangle is 1 − |i − 20k| / 20 there,
    // exact in integers, and only sets k and k + 1 reach the samples 20k < i < 20k + 20 between
    // their centres. Written for a microcontroller (the inference is most of a slow step's cost
    // on a Cortex-M4F), with the same sums in the same order over the same values as the loop it
    // replaces (`tests::centroid_before`), so the result is the same bits:
    // - y from a table (no division: VDIV.F32 takes 14 cycles);
    // - between two centres the aggregate max(min(s_k, T[r]), min(s_k+1, T[20 − r])) is
    //   piecewise: the falling clip min(s_k, T[r]) is s_k and then the triangle's falling flank,
    //   the rising clip is the rising flank and then s_k+1, and the first is non-increasing, the
    //   second non-decreasing, so the aggregate is the falling clip up to the first sample where
    //   the rising one exceeds it, and the rising clip from there. Three short walks find the
    //   breaks (exactly where the comparisons of the sample-by-sample loop switch), and each run
    //   adds its values (a constant or a table's flank) without a comparison;
    // - a segment whose two sets are both 0 is skipped: its samples' aggregate is +0.0, and adding
    //   +0.0 × y to non-negative sums leaves them exactly as they were (MF6 and MF7 have no rule,
    //   so at least one segment is skipped in every inference);
    // - min/max as plain comparisons ([`lesser`]), and no max with 0 (the aggregate's lower
    //   bound): set strengths are +0.0 or positive, the triangle is positive inside its support,
    //   so each clipped set already is.
    let (mut num, mut den) = (0.0f32, 0.0f32);
    let mut add = |agg: f32, y: f32| {
        num += agg * y;
        den += agg;
    };
    for k in 0..10 {
        let (falling, rising) = (sets[k], sets[k + 1]);
        if falling == 0.0 && rising == 0.0 {
            continue;
        }
        // Samples 20k ..= 20k + 19: r = 0 is set k's centre (set k + 1 is zero there).
        let ys = &Y[k * PER_SET..(k + 1) * PER_SET];
        add(lesser(falling, TRIANGLE[0]), ys[0]);
        let fall = |r: usize| lesser(falling, TRIANGLE[r]);
        let rise = |r: usize| lesser(rising, TRIANGLE[PER_SET - r]);
        // The falling clip is the flank from p on, the rising clip the constant from q on, and
        // the rising clip wins from c on (each in 1..=20). The guesses are where the continuous
        // triangles 1 − r/20 and r/20 cross the clips and each other; `first_from` makes them
        // exact.
        let n = PER_SET as f32;
        let p = first_from(near(n - n * falling) + 1, |r| TRIANGLE[r] < falling);
        let q = first_from(near(n * rising), |r| TRIANGLE[PER_SET - r] >= rising);
        let cross = if lesser(falling, rising) >= 0.5 {
            n / 2.0
        } else if falling <= rising {
            n * falling
        } else {
            n - n * rising
        };
        let c = first_from(near(cross) + 1, |r| rise(r) > fall(r));
        for &y in &ys[1..c.min(p)] {
            add(falling, y);
        }
        if p < c {
            for (&t, &y) in TRIANGLE[p..c].iter().zip(&ys[p..c]) {
                add(t, y);
            }
        }
        if c < q {
            // r = c..q takes T[20 − r]: T[20 − c] down to T[21 − q].
            for (&t, &y) in TRIANGLE[PER_SET + 1 - q..=PER_SET - c].iter().rev().zip(&ys[c..q]) {
                add(t, y);
            }
        }
        for &y in &ys[c.max(q)..] {
            add(rising, y);
        }
    }
    // Sample 200, MF10's centre, alone.
    add(lesser(sets[10], TRIANGLE[0]), Y[SAMPLES - 1]);
    if den > 1e-9 { (num / den).clamp(0.0, 1.0) } else { 0.0 }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    fn centre(set: &[Bell], level: Level) -> f32 {
        set[idx(level).min(set.len() - 1)].c
    }

    /// The straightforward aggregate over all 18 rules and all 11 sets, to check the fast one.
    fn aggregate_reference(strengths: &[f32; 18], y: f32) -> f32 {
        strengths.iter().zip(RULES.iter()).map(|(w, r)| w.min(output_membership(r.output, y))).fold(0.0, f32::max)
    }

    #[test]
    fn integer_powers_match_powf() {
        for &b in &[FORCE[0], FORCE[1], SOC[1], SPEED[0], SPEED[1]] {
            for k in 0..50 {
                let x = b.c + (k as f32 - 25.0) * b.a / 10.0;
                let u = libm::fabsf((x - b.c) / b.a);
                let r = 1.0 / (1.0 + libm::powf(u, 2.0 * b.b));
                assert!((b.eval(x) - r).abs() <= 1e-6 * r.max(1e-3), "{b:?} at {x}: {} vs {r}", b.eval(x));
            }
        }
    }

    #[test]
    fn grid_centroid_matches_the_reference_aggregate() {
        for &(f, s, v) in &[(300.0, 0.5, 10.0), (850.0, 0.9, 60.0), (1500.0, 0.1, 40.0), (1200.0, 0.3, 31.0)] {
            let inf = infer(f, s, v);
            let (mut num, mut den) = (0.0f32, 0.0f32);
            for i in 0..SAMPLES {
                let y = i as f32 / (SAMPLES - 1) as f32;
                let a = aggregate_reference(&inf.strengths, y);
                num += a * y;
                den += a;
            }
            assert!((inf.ratio - num / den).abs() < 1e-5, "({f}, {s}, {v}): {} vs {}", inf.ratio, num / den);
        }
    }

    /// Marsaglia's xorshift32: test inputs from a fixed seed.
    fn xorshift(x: &mut u32) -> u32 {
        *x ^= *x << 13;
        *x ^= *x >> 17;
        *x ^= *x << 5;
        *x
    }

    /// The centroid loop as it was before it was written for a microcontroller: every sample,
    /// three candidate sets, the triangle divided out, f32::min/max.
    fn centroid_before(strengths: &[f32; 18]) -> f32 {
        centroid_before_sets(&set_strengths(strengths))
    }

    fn centroid_before_sets(sets: &[f32; 11]) -> f32 {
        let (mut num, mut den) = (0.0f32, 0.0f32);
        for i in 0..SAMPLES {
            let mid = i / PER_SET;
            let mut agg = 0.0f32;
            for (k, w) in sets.iter().enumerate().take((mid + 1).min(10) + 1).skip(mid.saturating_sub(1)) {
                let dist = i.abs_diff(k * PER_SET);
                if dist < PER_SET {
                    agg = agg.max(w.min((PER_SET - dist) as f32 / PER_SET as f32));
                }
            }
            num += agg * (i as f32 / (SAMPLES - 1) as f32);
            den += agg;
        }
        if den > 1e-9 { (num / den).clamp(0.0, 1.0) } else { 0.0 }
    }

    #[test]
    fn the_microcontroller_centroid_is_the_same_bits_as_before() {
        let mut n = 0;
        for fi in 0..=80 {
            for si in 0..=40 {
                for vi in 0..=25 {
                    let (f, s, v) = (fi as f32 * 25.0 + 0.37, si as f32 * 0.025, vi as f32 * 5.0 + 0.5);
                    let inf = infer(f, s, v);
                    assert_eq!(inf.ratio.to_bits(), centroid_before(&inf.strengths).to_bits(), "({f}, {s}, {v})");
                    n += 1;
                }
            }
        }
        // Random set strengths too, zeros included (where the first or last sets do not fire).
        let mut x = 0x9E37_79B9u32;
        for _ in 0..20_000 {
            let mut w = [0.0f32; 18];
            for v in w.iter_mut() {
                let r = xorshift(&mut x);
                *v = if r.is_multiple_of(3) { 0.0 } else { (r % 100_001) as f32 / 100_000.0 };
            }
            let sets = set_strengths(&w);
            let ratio = centroid_of_sets(&sets);
            assert_eq!(ratio.to_bits(), centroid_before(&w).to_bits(), "{w:?}");
            n += 1;
        }
        assert!(n > 100_000);
    }

    /// The centroid's breaks fall where a set strength equals a triangle sample, or is next to
    /// one: every pair of such strengths (and 0, 1, ½ and their neighbours) on every pair of
    /// neighbouring sets, against the sample-by-sample loop, bit for bit.
    #[test]
    fn the_centroid_is_the_same_bits_at_every_break() {
        let up = |x: f32| f32::from_bits(x.to_bits() + 1);
        let down = |x: f32| if x > 0.0 { f32::from_bits(x.to_bits() - 1) } else { x };
        let mut values = std::vec![0.0f32, 1.0, 0.5, up(0.5), down(0.5), 1e-30, down(1.0)];
        for &t in TRIANGLE.iter() {
            values.extend([t, up(t), down(t)]);
        }
        let mut n = 0;
        for k in 0..10 {
            for &a in &values {
                for &b in &values {
                    let mut sets = [0.0f32; 11];
                    sets[k] = a;
                    sets[k + 1] = b;
                    // A third set elsewhere, so that the centroid is not one segment's alone.
                    sets[(k + 5) % 11] = 0.3;
                    assert_eq!(centroid_of_sets(&sets).to_bits(), centroid_before_sets(&sets).to_bits(), "{sets:?}");
                    n += 1;
                }
            }
        }
        assert!(n > 40_000, "{n}");
    }

    #[test]
    fn fast_aggregate_equals_the_reference_everywhere() {
        let mut x = 0x1234_5678u32;
        for _ in 0..2000 {
            let mut w = [0.0f32; 18];
            for v in w.iter_mut() {
                *v = (xorshift(&mut x) % 1001) as f32 / 1000.0;
            }
            for k in 0..=1000 {
                let y = k as f32 / 1000.0;
                assert_eq!(aggregate(&w, y), aggregate_reference(&w, y), "y {y}");
            }
        }
    }

    #[test]
    fn bells_have_their_crossovers() {
        // Speed L and H cross near 32 (docs/reference/plant-data.md §8).
        assert!((SPEED[0].eval(32.0) - 0.5).abs() < 1e-6 && (SPEED[1].eval(32.0) - 0.5).abs() < 1e-6);
        assert_eq!(FORCE[1].eval(850.0), 1.0);
    }

    #[test]
    fn every_rule_fires_fully_at_its_centres_and_dominates_there() {
        for (i, rule) in RULES.iter().enumerate() {
            let f = centre(&FORCE, rule.force);
            let s = centre(&SOC, rule.soc);
            let v = if rule.speed == Level::L { SPEED[0].c } else { SPEED[1].c };
            let inf = infer(f, s, v);
            assert_eq!(inf.strengths[i], 1.0, "rule {i} {rule:?}");
            for (j, w) in inf.strengths.iter().enumerate() {
                if j != i {
                    assert!(*w < 1.0, "rule {j} also fires fully at rule {i}'s centres");
                }
            }
            // The rule gives its output: the aggregate's maxima are exactly at its set's centre
            // (mean of maxima = the rule's output). The centroid is pulled by partially firing
            // neighbours; see the module docs for how far.
            let y = f32::from(rule.output) * 0.1;
            assert_eq!(aggregate(&inf.strengths, y), 1.0, "rule {i}");
            let grid = (0..SAMPLES).map(|k| k as f32 / (SAMPLES - 1) as f32);
            let peak = grid.clone().map(|x| aggregate(&inf.strengths, x)).fold(0.0f32, f32::max);
            let maxima: std::vec::Vec<f32> = grid.filter(|&x| aggregate(&inf.strengths, x) >= peak - 1e-5).collect();
            let mom = maxima.iter().sum::<f32>() / maxima.len() as f32;
            let half_sample = 0.5 / (SAMPLES - 1) as f32;
            assert!((mom - y).abs() <= half_sample, "rule {i} {rule:?}: mean of maxima {mom} vs {y}");
        }
    }
}

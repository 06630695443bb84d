//! Longitudinal tyre force: the simplified Pacejka magic formula.
//!
//! μ(κ) = D·sin(C·atan(Bκ − E(Bκ − atan Bκ))), F_x = μ·F_z, with the coefficients of the MathWorks
//! "Tire-Road Interaction (Magic Formula)" block per surface (docs/reference/plant-data.md §6). A scenario can set
//! any peak μ: the dry curve's shape (B, C, E) with D = μ, because adhesion is what fault scripts
//! vary and the shape is what the controller's slip detector must not be tuned to.

use serde::{Deserialize, Serialize};

use crate::error::ParamError;

/// Magic-formula coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MagicFormula {
    /// Stiffness factor.
    pub b: f64,
    /// Shape factor.
    pub c: f64,
    /// Peak factor (peak μ).
    pub d: f64,
    /// Curvature factor.
    pub e: f64,
}

impl MagicFormula {
    /// Adhesion coefficient at slip `kappa` (negative when braking).
    pub fn mu(&self, kappa: f64) -> f64 {
        let bk = self.b * kappa;
        self.d * (self.c * (bk - self.e * (bk - bk.atan())).atan()).sin()
    }

    /// μ and dμ/dκ at `kappa`.
    pub fn mu_and_slope(&self, kappa: f64) -> (f64, f64) {
        let bk = self.b * kappa;
        let inner = bk - self.e * (bk - bk.atan());
        let phi = self.c * inner.atan();
        let dinner = self.b * (1.0 - self.e + self.e / (1.0 + bk * bk));
        let dphi = self.c / (1.0 + inner * inner) * dinner;
        let (s, c) = phi.sin_cos();
        (self.d * s, self.d * c * dphi)
    }

    /// Slip and μ at the peak of the curve for κ in [0, 1] (golden-section search).
    pub fn peak(&self) -> (f64, f64) {
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        let g = (5f64.sqrt() - 1.0) / 2.0;
        for _ in 0..200 {
            let a = hi - g * (hi - lo);
            let b = lo + g * (hi - lo);
            if self.mu(a) < self.mu(b) {
                lo = a;
            } else {
                hi = b;
            }
        }
        let k = (lo + hi) / 2.0;
        (k, self.mu(k))
    }
}

/// The magic formula's shape (B, C, E with D = 1) tabulated on κ ∈ [0, 1] for cubic Hermite
/// interpolation: the values and exact slopes at 1025 nodes, μ odd in κ.
///
/// Why: the plant evaluates μ and dμ/dκ for both tyres in every sub-step, and the formula's two
/// `atan` and one `sin_cos` were the largest single cost of a step. The interpolant takes a few
/// multiplications. Its error, measured against the formula on 10⁶ points per shipped shape
/// (`the_table_matches_the_formula` below): |Δμ| ≤ 5 × 10⁻⁹·D (measured 4.5 × 10⁻⁹, wet) and
/// |Δ(dμ/dκ)| ≤ 10⁻⁶·D·B·C (measured 5.1 × 10⁻⁷; D·B·C is the slope at κ = 0), far below any
/// tyre's real uncertainty. The slope returned is the
/// interpolant's own derivative, so the wheel's implicit solve sees a consistent curve.
#[derive(Clone, Debug)]
pub struct TyreTable {
    shape: (f64, f64, f64),
    /// (μ, h·dμ/dκ) at κ = i/N, i = 0..=N.
    nodes: Vec<[f64; 2]>,
}

impl TyreTable {
    /// Intervals on [0, 1].
    pub const INTERVALS: usize = 1024;

    /// The table of `mf`'s shape (its D is ignored: μ scales with it).
    pub fn new(mf: &MagicFormula) -> Self {
        let unit = MagicFormula { d: 1.0, ..*mf };
        let h = 1.0 / Self::INTERVALS as f64;
        let nodes = (0..=Self::INTERVALS)
            .map(|i| {
                let (mu, slope) = unit.mu_and_slope(i as f64 * h);
                [mu, slope * h]
            })
            .collect();
        Self { shape: (mf.b, mf.c, mf.e), nodes }
    }

    /// The table of a surface's shape, built once per process: there are four shapes (a custom
    /// μ has the dry one), so a surface change during a run builds nothing.
    pub fn of(surface: Surface) -> &'static TyreTable {
        static TABLES: std::sync::OnceLock<[TyreTable; 4]> = std::sync::OnceLock::new();
        let tables = TABLES.get_or_init(|| {
            [Surface::Dry, Surface::Wet, Surface::Snow, Surface::Ice].map(|s| TyreTable::new(&s.coefficients()))
        });
        &tables[match surface {
            Surface::Dry | Surface::Custom { .. } => 0,
            Surface::Wet => 1,
            Surface::Snow => 2,
            Surface::Ice => 3,
        }]
    }

    /// Whether this table is of `mf`'s shape.
    pub fn fits(&self, mf: &MagicFormula) -> bool {
        self.shape == (mf.b, mf.c, mf.e)
    }

    /// μ and dμ/dκ at `kappa` for peak factor `d`; `kappa` beyond ±1 reads as ±1.
    #[inline]
    pub fn mu_and_slope(&self, d: f64, kappa: f64) -> (f64, f64) {
        let n = Self::INTERVALS;
        let x = kappa.abs().min(1.0) * n as f64;
        let i = (x as usize).min(n - 1);
        let t = x - i as f64;
        let ([y0, m0], [y1, m1]) = (self.nodes[i], self.nodes[i + 1]);
        let (t2, t3) = (t * t, t * t * t);
        let value =
            (2.0 * t3 - 3.0 * t2 + 1.0) * y0 + (t3 - 2.0 * t2 + t) * m0 + (3.0 * t2 - 2.0 * t3) * y1 + (t3 - t2) * m1;
        let dvalue = (6.0 * t2 - 6.0 * t) * (y0 - y1) + (3.0 * t2 - 4.0 * t + 1.0) * m0 + (3.0 * t2 - 2.0 * t) * m1;
        let mu = if kappa < 0.0 { -value } else { value };
        (d * mu, d * dvalue * n as f64)
    }
}

/// A road surface: `"dry"`, `"wet"`, `"snow"`, `"ice"`, or `{ mu = 0.45 }` (and nothing else in
/// that table: a misspelt key is an error, not a silent default).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Surface {
    /// Dry asphalt: B 10, C 1.9, D 1.0, E 0.97.
    Dry,
    /// Wet asphalt: B 12, C 2.3, D 0.82, E 1.0.
    Wet,
    /// Snow: B 5, C 2.0, D 0.3, E 1.0.
    Snow,
    /// Ice: B 4, C 2.0, D 0.1, E 1.0.
    Ice,
    /// Any peak adhesion, on the dry curve's shape: `{ mu = 0.45 }`.
    #[serde(untagged)]
    Custom {
        /// Peak adhesion coefficient.
        mu: f64,
    },
}

impl<'de> Deserialize<'de> for Surface {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Surface;
            fn expecting(&self, f: &mut core::fmt::Formatter) -> core::fmt::Result {
                f.write_str("\"dry\", \"wet\", \"snow\", \"ice\" or { mu = … }")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Surface, E> {
                match v {
                    "dry" => Ok(Surface::Dry),
                    "wet" => Ok(Surface::Wet),
                    "snow" => Ok(Surface::Snow),
                    "ice" => Ok(Surface::Ice),
                    other => Err(E::unknown_variant(other, &["dry", "wet", "snow", "ice", "{ mu = … }"])),
                }
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Surface, A::Error> {
                let mut mu = None;
                while let Some(key) = map.next_key::<String>()? {
                    if key == "mu" && mu.is_none() {
                        mu = Some(map.next_value::<f64>()?);
                    } else if key == "mu" {
                        return Err(serde::de::Error::duplicate_field("mu"));
                    } else {
                        return Err(serde::de::Error::unknown_field(&key, &["mu"]));
                    }
                }
                mu.map(|mu| Surface::Custom { mu }).ok_or_else(|| serde::de::Error::missing_field("mu"))
            }
        }
        d.deserialize_any(V)
    }
}

impl Surface {
    /// The magic-formula coefficients.
    pub fn coefficients(self) -> MagicFormula {
        match self {
            Surface::Dry => MagicFormula { b: 10.0, c: 1.9, d: 1.0, e: 0.97 },
            Surface::Wet => MagicFormula { b: 12.0, c: 2.3, d: 0.82, e: 1.0 },
            Surface::Snow => MagicFormula { b: 5.0, c: 2.0, d: 0.3, e: 1.0 },
            Surface::Ice => MagicFormula { b: 4.0, c: 2.0, d: 0.1, e: 1.0 },
            Surface::Custom { mu } => MagicFormula { b: 10.0, c: 1.9, d: mu, e: 0.97 },
        }
    }

    /// Checks a custom μ.
    pub fn validate(self, field: &str) -> Result<(), ParamError> {
        match self {
            Surface::Custom { mu } if !(mu.is_finite() && mu > 0.0 && mu <= 2.0) => Err(ParamError::Invalid {
                field: field.to_string(),
                problem: format!("mu must be within (0, 2] (got {mu})"),
            }),
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod table_tests {
    use super::*;

    #[test]
    fn the_table_matches_the_formula() {
        for surface in [Surface::Dry, Surface::Wet, Surface::Snow, Surface::Ice, Surface::Custom { mu: 1.3 }] {
            let mf = surface.coefficients();
            let table = TyreTable::of(surface);
            assert!(table.fits(&mf));
            let (mut worst_mu, mut worst_slope) = (0.0f64, 0.0f64);
            let n = 1_000_000;
            for i in 0..=n {
                let kappa = -1.0 + 2.0 * f64::from(i) / f64::from(n);
                let (mu, slope) = mf.mu_and_slope(kappa);
                let (tmu, tslope) = table.mu_and_slope(mf.d, kappa);
                worst_mu = worst_mu.max((mu - tmu).abs() / mf.d);
                worst_slope = worst_slope.max((slope - tslope).abs() / (mf.d * mf.b * mf.c));
            }
            assert!(worst_mu <= 5e-9, "{surface:?}: μ off by {worst_mu:e}·D");
            assert!(worst_slope <= 1e-6, "{surface:?}: slope off by {worst_slope:e}·D·B·C");
        }
        // Beyond the table's range it reads the ends, as the plant's slip clamp does.
        let mf = Surface::Dry.coefficients();
        let t = TyreTable::new(&mf);
        assert_eq!(t.mu_and_slope(1.0, -3.0), t.mu_and_slope(1.0, -1.0));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn peak_mu_and_slip_per_surface_match_the_reference_table() {
        // docs/reference/plant-data.md §6: peak μ and slip at peak, printed to three decimals. For C = 2, E = 1
        // the peak is at κ = tan(1)/B exactly: 0.3115 for snow, which the table rounds to 0.312.
        assert!((Surface::Snow.coefficients().peak().0 - 1f64.tan() / 5.0).abs() < 1e-6);
        for (surface, mu, slip) in [
            (Surface::Dry, 1.000, 0.180),
            (Surface::Wet, 0.820, 0.088),
            (Surface::Snow, 0.300, 0.312),
            (Surface::Ice, 0.100, 0.389),
        ] {
            let (k, m) = surface.coefficients().peak();
            assert!((m - mu).abs() < 5e-4, "{surface:?}: peak μ {m}");
            assert!((k - slip).abs() < 1e-3, "{surface:?}: slip at peak {k}");
        }
    }

    #[test]
    fn curve_is_odd_and_its_slope_matches_a_finite_difference() {
        let mf = Surface::Wet.coefficients();
        for k in [-0.9, -0.3, -0.05, 0.0, 0.02, 0.2, 0.7] {
            assert!((mf.mu(k) + mf.mu(-k)).abs() < 1e-12);
            let (m, s) = mf.mu_and_slope(k);
            assert_eq!(m, mf.mu(k));
            let fd = (mf.mu(k + 1e-6) - mf.mu(k - 1e-6)) / 2e-6;
            assert!((s - fd).abs() < 1e-4 * fd.abs().max(1.0), "k {k}: {s} vs {fd}");
        }
    }

    #[test]
    fn custom_mu_scales_the_dry_curve() {
        let (_, m) = Surface::Custom { mu: 0.45 }.coefficients().peak();
        assert!((m - 0.45).abs() < 1e-3);
        assert!(Surface::Custom { mu: -1.0 }.validate("s").is_err());
        assert!(Surface::Custom { mu: f64::NAN }.validate("s").is_err());
    }

    #[test]
    fn a_surface_table_accepts_mu_and_nothing_else() {
        #[derive(Deserialize)]
        struct T {
            s: Surface,
        }
        let t: T = toml::from_str("s = { mu = 0.45 }").unwrap();
        assert_eq!(t.s, Surface::Custom { mu: 0.45 });
        assert_eq!(toml::from_str::<T>("s = \"ice\"").unwrap().s, Surface::Ice);
        let e = toml::from_str::<T>("s = { mu = 0.45, typo = 1 }").err().unwrap().to_string();
        assert!(e.contains("unknown field `typo`"), "{e}");
        assert!(toml::from_str::<T>("s = \"mud\"").is_err());
        assert!(toml::from_str::<T>("s = {}").is_err());
    }
}

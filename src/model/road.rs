//! Road roughness (docs/model.md §6).
//!
//! The road is a Gaussian random profile with the one-sided displacement PSD
//!
//! ```text
//!     S(n) = Ar · (n / n0)^−2      [m³/cycle],   n in cycles/m,   n0 = 1/(2π),
//! ```
//!
//! realised as a sum of cosines with random phases,
//!
//! ```text
//!     r(x) = Σ_{k=1}^{N/2} sqrt(2 S(n_k) Δn) · cos(2π n_k (x − x0) + θ_k),   n_k = k Δn,
//! ```
//!
//! which at the grid points `x_j = x0 + j Δx` (with `Δn = 1/(N Δx)`) is exactly the real part
//! of an unnormalised inverse DFT of `X_k = A_k e^{iθ_k}`: one FFT gives all N points.
//! rustfft's inverse computes `Σ_k X_k e^{+2πi kj/N}` without the `1/N` factor, which is
//! the sum we want as it stands.
//!
//! The phases come from ChaCha20 seeded with the seed's little-endian bytes, each phase from one
//! `u64` by its top 53 bits. Both steps are fixed here rather than left to a library's
//! conveniences (whose algorithms may change between versions), so a seed gives the same road
//! on every platform and every version of this crate.

use std::f64::consts::PI;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha20Rng;
use rustfft::FftPlanner;
use rustfft::num_complex::Complex;
use serde::{Deserialize, Serialize};

use super::error::ModelError;

/// The reference spatial frequency `n0 = 1/(2π)` cycle/m of the PSD.
pub const N0_CYCLES_PER_M: f64 = 1.0 / (2.0 * PI);

/// How a class's printed roughness coefficient is read (docs/model.md §6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum RoadReading {
    /// As the paper computed its three classes: `S(n) = (Ar/2π)·(n/n0)^−2` (the paper's formula
    /// with n read in rad/m throughout), 2π weaker than the literal form.
    Paper,
    /// The form of the module docs as it stands: ISO 8608 classes and custom coefficients.
    Literal,
}

impl RoadReading {
    /// The reading as written in answers: `paper`, `literal`.
    pub fn name(self) -> &'static str {
        match self {
            RoadReading::Paper => "paper",
            RoadReading::Literal => "literal",
        }
    }
}

/// An ISO 8608 road class, A (smoothest) to H.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, utoipa::ToSchema)]
pub enum IsoClass {
    A,
    B,
    C,
    D,
    E,
    F,
    G,
    H,
}

impl IsoClass {
    /// Every class, smoothest first.
    pub const ALL: [IsoClass; 8] = [
        IsoClass::A,
        IsoClass::B,
        IsoClass::C,
        IsoClass::D,
        IsoClass::E,
        IsoClass::F,
        IsoClass::G,
        IsoClass::H,
    ];

    /// The class's index k: 0 for A … 7 for H.
    pub fn index(self) -> i32 {
        self as i32
    }

    /// The class's geometric-mean displacement PSD at n = 0.1 cycle/m, `Gd = 16e-6 · 4^k` m³.
    pub fn geometric_mean_gd_m3(self) -> f64 {
        16e-6 * 4f64.powi(self.index())
    }

    /// The class's `Ar` in the form `S(n) = Ar (n/n0)^−2`: `Gd · (0.2π)²` (docs/model.md §6).
    pub fn roughness_coefficient_m3(self) -> f64 {
        self.geometric_mean_gd_m3() * GD_TO_AR
    }

    /// The class a coefficient `Ar` (in the form `S(n) = Ar (n/n0)^−2`) falls in. ISO 8608
    /// bounds each class at half and twice its geometric mean (A from 0 to 32e-6 m³ in Gd,
    /// H from 131072e-6 up); a smooth road (`Ar = 0`) falls in A.
    pub fn of_coefficient(ar_m3: f64) -> IsoClass {
        let gd = ar_m3 / GD_TO_AR;
        IsoClass::ALL
            .into_iter()
            .find(|c| gd < 2.0 * c.geometric_mean_gd_m3())
            .unwrap_or(IsoClass::H)
    }
}

/// `Ar = Gd · (2π · 0.1)²`: from ISO 8608's PSD at n = 0.1 cycle/m to the coefficient at
/// `n0 = 1/(2π)` of a waviness-2 PSD.
const GD_TO_AR: f64 = (0.2 * PI) * (0.2 * PI);

/// A road-roughness class.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoadClass {
    /// A perfectly smooth road (`Ar = 0`).
    None,
    /// The paper's very good road, printed `Ar = 5e-6 m³`.
    VeryGood,
    /// The paper's good road, printed `Ar = 20e-6 m³`.
    Good,
    /// The paper's average road, printed `Ar = 80e-6 m³`.
    Average,
    /// ISO 8608 class A (`Gd(0.1) = 16e-6 m³`).
    IsoA,
    /// ISO 8608 class B.
    IsoB,
    /// ISO 8608 class C.
    IsoC,
    /// ISO 8608 class D.
    IsoD,
    /// ISO 8608 class E.
    IsoE,
    /// ISO 8608 class F.
    IsoF,
    /// ISO 8608 class G.
    IsoG,
    /// ISO 8608 class H.
    IsoH,
}

impl RoadClass {
    /// Every class, in order of roughness within each family.
    pub const ALL: [RoadClass; 12] = [
        RoadClass::None,
        RoadClass::VeryGood,
        RoadClass::Good,
        RoadClass::Average,
        RoadClass::IsoA,
        RoadClass::IsoB,
        RoadClass::IsoC,
        RoadClass::IsoD,
        RoadClass::IsoE,
        RoadClass::IsoF,
        RoadClass::IsoG,
        RoadClass::IsoH,
    ];

    /// The coefficient as the source prints it (m³): the paper's Table 2 for its classes,
    /// `Gd · (0.2π)²` for the ISO 8608 ones.
    pub fn printed_coefficient_m3(self) -> f64 {
        match self {
            RoadClass::None => 0.0,
            RoadClass::VeryGood => 5e-6,
            RoadClass::Good => 20e-6,
            RoadClass::Average => 80e-6,
            RoadClass::IsoA => IsoClass::A.roughness_coefficient_m3(),
            RoadClass::IsoB => IsoClass::B.roughness_coefficient_m3(),
            RoadClass::IsoC => IsoClass::C.roughness_coefficient_m3(),
            RoadClass::IsoD => IsoClass::D.roughness_coefficient_m3(),
            RoadClass::IsoE => IsoClass::E.roughness_coefficient_m3(),
            RoadClass::IsoF => IsoClass::F.roughness_coefficient_m3(),
            RoadClass::IsoG => IsoClass::G.roughness_coefficient_m3(),
            RoadClass::IsoH => IsoClass::H.roughness_coefficient_m3(),
        }
    }

    /// How the printed coefficient is read: the paper's classes as the paper computed them,
    /// the ISO classes literally (docs/model.md §6).
    pub fn reading(self) -> RoadReading {
        match self {
            RoadClass::None | RoadClass::VeryGood | RoadClass::Good | RoadClass::Average => RoadReading::Paper,
            _ => RoadReading::Literal,
        }
    }

    /// The roughness coefficient `Ar` (m³/cycle) used, in the form `S(n) = Ar (n/n0)^−2`.
    ///
    /// The paper's three classes are read as the paper computed them, 2π weaker than printed
    /// (0.796e-6, 3.18e-6 and 12.7e-6 m³: ISO class A, A, and B by 0.8 % over the A/B bound,
    /// which docs/model.md §6 rounds to "inside A"); the ISO 8608 classes give
    /// the geometric-mean PSD at n = 0.1 cycle/m, `Gd = 16e-6 · 4^k` for class k = 0 (A) … 7
    /// (H), with waviness 2, which is `Ar = Gd · (0.2π)²` (docs/model.md §6).
    pub fn roughness_coefficient_m3(self) -> f64 {
        match self.reading() {
            RoadReading::Paper => self.printed_coefficient_m3() / (2.0 * PI),
            RoadReading::Literal => self.printed_coefficient_m3(),
        }
    }

    /// The class's name as used in requests.
    pub const fn name(self) -> &'static str {
        match self {
            RoadClass::None => "none",
            RoadClass::VeryGood => "very_good",
            RoadClass::Good => "good",
            RoadClass::Average => "average",
            RoadClass::IsoA => "iso_a",
            RoadClass::IsoB => "iso_b",
            RoadClass::IsoC => "iso_c",
            RoadClass::IsoD => "iso_d",
            RoadClass::IsoE => "iso_e",
            RoadClass::IsoF => "iso_f",
            RoadClass::IsoG => "iso_g",
            RoadClass::IsoH => "iso_h",
        }
    }
}

/// How a road profile is generated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoadSpec {
    /// Roughness coefficient `Ar` (m³/cycle); zero is a smooth road.
    pub roughness_coefficient_m3: f64,
    /// Seed of the phase generator.
    pub seed: u64,
    /// Number of profile points N (even).
    pub points: usize,
    /// Length of the profile (m).
    pub length_m: f64,
    /// Position of the first point x0 (m).
    pub start_m: f64,
}

impl Default for RoadSpec {
    /// The paper's set-up: 16384 points over 2048 m from x0 = −60 m, seed 1, smooth.
    fn default() -> Self {
        Self {
            roughness_coefficient_m3: 0.0,
            seed: 1,
            points: 16384,
            length_m: 2048.0,
            start_m: -60.0,
        }
    }
}

impl RoadSpec {
    /// Whether the road has any roughness.
    pub fn is_rough(&self) -> bool {
        self.roughness_coefficient_m3 > 0.0
    }

    /// Checks the sizes.
    pub fn validate(&self) -> Result<(), ModelError> {
        if !(self.points >= 16 && self.points <= 1 << 22 && self.points.is_multiple_of(2)) {
            return Err(ModelError::OutOfRange {
                name: "road.points",
                value: self.points as f64,
                allowed: "an even number from 16 to 4194304",
            });
        }
        if !(self.length_m.is_finite() && self.length_m > 0.0) {
            return Err(ModelError::OutOfRange {
                name: "road.length_m",
                value: self.length_m,
                allowed: "(0, ∞) m",
            });
        }
        if !(self.roughness_coefficient_m3.is_finite() && self.roughness_coefficient_m3 >= 0.0) {
            return Err(ModelError::OutOfRange {
                name: "road.roughness_coefficient_m3",
                value: self.roughness_coefficient_m3,
                allowed: "[0, ∞) m³",
            });
        }
        Ok(())
    }
}

/// A generated road profile: heights at equally spaced points, and slopes at the midpoints.
///
/// The profile is periodic with period `N·Δx` = `length_m`: docs/model.md §6's sum of harmonics
/// `n_k = k·Δn`, `Δn = 1/length`, repeats exactly after one length, and its points (one
/// inverse FFT) are one period of it. So a run longer than the profile, or one that starts
/// before `x0`, drives the same road again rather than leaving it: no run is refused for the
/// road's extent. Sampling gust entries along one road ([`super::crossing`]) stops where the
/// road would repeat.
#[derive(Debug, Clone, PartialEq)]
pub struct RoadProfile {
    /// Position of the first point (m).
    pub start_m: f64,
    /// Point spacing Δx (m).
    pub spacing_m: f64,
    /// Heights r(x_j) (m), one period.
    pub heights_m: Vec<f64>,
    /// Slopes `(r_{j+1} − r_j)/Δx` at the midpoints `x_j + Δx/2`, the last one across the
    /// period's end (`r_N = r_0`).
    slopes: Vec<f64>,
    /// The roughness coefficient it was generated with (m³/cycle), if known.
    pub roughness_coefficient_m3: Option<f64>,
}

/// The random phases θ_1 … θ_{count} of a seed, in draw order (docs/model.md §6).
pub fn phases(seed: u64, count: usize) -> Vec<f64> {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    let mut rng = ChaCha20Rng::from_seed(key);
    // Top 53 bits → uniform on [0, 1) with every value exactly representable.
    let scale = 2.0 * PI / (1u64 << 53) as f64;
    (0..count).map(|_| (rng.next_u64() >> 11) as f64 * scale).collect()
}

/// Generates the profile of docs/model.md §6 by one inverse FFT.
pub fn generate(spec: &RoadSpec) -> Result<RoadProfile, ModelError> {
    spec.validate()?;
    let n = spec.points;
    let dx = spec.length_m / n as f64;
    let dn = 1.0 / spec.length_m;
    let theta = phases(spec.seed, n / 2);
    let mut spectrum = vec![Complex::new(0.0, 0.0); n];
    for k in 1..=n / 2 {
        let nk = k as f64 * dn;
        let psd = spec.roughness_coefficient_m3 * (nk / N0_CYCLES_PER_M).powi(-2);
        let amplitude = (2.0 * psd * dn).sqrt();
        spectrum[k] = Complex::from_polar(amplitude, theta[k - 1]);
    }
    FftPlanner::new().plan_fft_inverse(n).process(&mut spectrum);
    let heights_m: Vec<f64> = spectrum.iter().map(|c| c.re).collect();
    let mut profile = RoadProfile::from_heights(spec.start_m, dx, heights_m);
    profile.roughness_coefficient_m3 = Some(spec.roughness_coefficient_m3);
    Ok(profile)
}

impl RoadProfile {
    /// A profile from one period of heights (useful for tests and user-supplied profiles).
    pub fn from_heights(start_m: f64, spacing_m: f64, heights_m: Vec<f64>) -> Self {
        let n = heights_m.len();
        let slopes = (0..n)
            .map(|j| (heights_m[(j + 1) % n] - heights_m[j]) / spacing_m)
            .collect();
        Self {
            start_m,
            spacing_m,
            heights_m,
            slopes,
            roughness_coefficient_m3: None,
        }
    }

    /// The bytes its points hold (a height and a slope each).
    pub fn bytes(&self) -> usize {
        (self.heights_m.len() + self.slopes.len()) * std::mem::size_of::<f64>()
    }

    /// The length after which the profile repeats, `N·Δx` (m).
    pub fn period_m(&self) -> f64 {
        self.heights_m.len() as f64 * self.spacing_m
    }

    /// Height at x, linearly interpolated between points, the profile repeating every period.
    #[inline]
    pub fn height_m(&self, x_m: f64) -> f64 {
        interpolate(&self.heights_m, (x_m - self.start_m) / self.spacing_m)
    }

    /// Slope dr/dx at x: the finite-difference slopes sit at the segment midpoints and are
    /// interpolated linearly between them (docs/model.md §6).
    #[inline]
    pub fn slope(&self, x_m: f64) -> f64 {
        interpolate(&self.slopes, (x_m - self.start_m) / self.spacing_m - 0.5)
    }

    /// [`RoadProfile::height_m`] and [`RoadProfile::slope`] at x, the position in points
    /// worked out once for both.
    #[inline]
    pub fn height_and_slope(&self, x_m: f64) -> (f64, f64) {
        let position = (x_m - self.start_m) / self.spacing_m;
        (
            interpolate(&self.heights_m, position),
            interpolate(&self.slopes, position - 0.5),
        )
    }
}

/// Linear interpolation in one period of `values` at `position` (in points), wrapping.
#[inline]
fn interpolate(values: &[f64], position: f64) -> f64 {
    let n = values.len();
    // Within the first period (a run's usual case) the remainder is the position itself and
    // truncation is the floor: the same answer without fmod and floor, which x86-64's baseline
    // makes library calls.
    let p = if position >= 0.0 && position < n as f64 {
        position
    } else {
        position.rem_euclid(n as f64)
    };
    // rem_euclid can round up to n itself for a tiny negative position.
    let j = (p as usize).min(n - 1);
    let f = p - j as f64;
    // The next point, wrapping at the period's end (a compare, not an integer division).
    let next = if j + 1 == n { 0 } else { j + 1 };
    values[j] + f * (values[next] - values[j])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(ar: f64, seed: u64) -> RoadSpec {
        RoadSpec {
            roughness_coefficient_m3: ar,
            seed,
            ..RoadSpec::default()
        }
    }

    /// docs/model.md §6's sum of harmonics evaluated directly at `x`, for a road `s` of 256 points with
    /// coefficient 20e-6 m³ and seed 7.
    fn cosine_sum(s: &RoadSpec, x: f64) -> f64 {
        let th = phases(7, 128);
        let dn = 1.0 / s.length_m;
        (1..=128)
            .map(|k| {
                let nk = k as f64 * dn;
                let a = (2.0 * 20e-6 * (nk / N0_CYCLES_PER_M).powi(-2) * dn).sqrt();
                a * (2.0 * PI * nk * (x - s.start_m) + th[k - 1]).cos()
            })
            .sum()
    }

    fn short_road() -> RoadSpec {
        RoadSpec {
            points: 256,
            length_m: 32.0,
            ..spec(20e-6, 7)
        }
    }

    #[test]
    fn the_fft_equals_the_cosine_sum() {
        // The direct sum of docs/model.md §6 at a few points, against the FFT.
        let s = short_road();
        let p = generate(&s).unwrap();
        for j in [0usize, 1, 17, 100, 255] {
            let x = s.start_m + j as f64 * s.length_m / 256.0;
            assert!((cosine_sum(&s, x) - p.heights_m[j]).abs() < 1e-12, "j = {j}");
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_profile_and_another_seed_another() {
        let a = generate(&spec(80e-6, 3)).unwrap();
        let b = generate(&spec(80e-6, 3)).unwrap();
        let c = generate(&spec(80e-6, 4)).unwrap();
        assert_eq!(a, b);
        assert!(a.heights_m.iter().zip(&c.heights_m).any(|(x, y)| x != y));
    }

    #[test]
    fn phases_are_portable() {
        // Pinned values: ChaCha20 with the seed's bytes as key; if these move, every published
        // road moves with them.
        assert_eq!(
            phases(1, 3),
            [3.6096413812182435, 3.2729845081668545, 2.1004549281630482]
        );
        assert!(phases(9, 1000).iter().all(|t| (0.0..2.0 * PI).contains(t)));
    }

    #[test]
    fn interpolation_wraps_as_the_plain_remainder_does() {
        // The plain definition, with rem_euclid and floor everywhere, against the fast path
        // inside the first period and the remainder outside it.
        let plain = |values: &[f64], position: f64| {
            let n = values.len();
            let p = position.rem_euclid(n as f64);
            let j = (p.floor() as usize).min(n - 1);
            values[j] + (p - j as f64) * (values[(j + 1) % n] - values[j])
        };
        let values: Vec<f64> = (0..7).map(|i| ((i * 37 % 11) as f64 - 5.0) * 1e-3).collect();
        let n = values.len() as f64;
        let mut positions = vec![0.0, -0.0, n, -n, n - 1e-12, -1e-300, 1e300, -3.25 * n];
        positions.extend((-300..300).map(|k| k as f64 * 0.0371));
        for x in positions {
            assert_eq!(interpolate(&values, x).to_bits(), plain(&values, x).to_bits(), "at {x}");
        }
    }

    #[test]
    fn ar_zero_is_flat() {
        let p = generate(&spec(0.0, 1)).unwrap();
        assert!(p.heights_m.iter().all(|h| *h == 0.0));
    }

    #[test]
    fn interpolation_is_linear_and_slopes_sit_at_midpoints() {
        let p = RoadProfile::from_heights(0.0, 1.0, vec![0.0, 1.0, 3.0]);
        assert_eq!(p.height_m(0.5), 0.5);
        assert_eq!(p.height_m(1.5), 2.0);
        // Slopes 1 at x = 0.5 and 2 at x = 1.5: halfway is 1.5.
        assert_eq!(p.slope(1.0), 1.5);
        assert_eq!(p.slope(0.5), 1.0);
        // One period is three points: from the last point back to the first, and behind x0.
        assert_eq!(p.height_m(2.5), 1.5);
        assert_eq!(p.height_m(-0.5), 1.5);
        assert_eq!(p.height_m(3.0), 0.0);
    }

    #[test]
    fn the_papers_classes_are_read_2pi_weaker_and_fall_in_iso_a() {
        // docs/model.md §6: 0.796e-6, 3.18e-6, 12.7e-6 m³.
        // docs/model.md §6 calls all three "inside ISO class A"; by ISO 8608's bounds (half and twice the
        // geometric mean) the average road's Gd = 12.73e-6 / 0.3948 = 32.25e-6 m³ lies 0.8 %
        // above A's upper bound of 32e-6 m³, so it falls in B, at the boundary.
        for (class, expected, iso) in [
            (RoadClass::VeryGood, 0.796e-6, IsoClass::A),
            (RoadClass::Good, 3.18e-6, IsoClass::A),
            (RoadClass::Average, 12.7e-6, IsoClass::B),
        ] {
            let ar = class.roughness_coefficient_m3();
            assert!((ar / expected - 1.0).abs() < 3e-3, "{class:?}: {ar}");
            assert_eq!(class.reading(), RoadReading::Paper);
            assert_eq!(IsoClass::of_coefficient(ar), iso, "{class:?}");
        }
        let gd_average = RoadClass::Average.roughness_coefficient_m3() / (0.2 * PI).powi(2);
        assert!(gd_average > 32e-6 && gd_average < 32.3e-6, "{gd_average}");
        // Read literally, the average road would be class C (80e-6 / 0.3948 = 203e-6 m³ in Gd).
        assert_eq!(IsoClass::of_coefficient(80e-6), IsoClass::C);
        assert_eq!(RoadClass::IsoC.reading(), RoadReading::Literal);
    }

    #[test]
    fn each_iso_class_holds_its_geometric_mean_and_the_bounds_split_them() {
        for (k, class) in IsoClass::ALL.into_iter().enumerate() {
            let mean = 16e-6 * 4f64.powi(k as i32) * (0.2 * PI).powi(2);
            assert_eq!(IsoClass::of_coefficient(mean), class);
            // Just inside twice the mean is still this class; just above is the next.
            let upper = 2.0 * mean;
            assert_eq!(IsoClass::of_coefficient(upper * (1.0 - 1e-9)), class);
            if k < 7 {
                assert_eq!(IsoClass::of_coefficient(upper * (1.0 + 1e-9)), IsoClass::ALL[k + 1]);
            }
        }
        assert_eq!(IsoClass::of_coefficient(0.0), IsoClass::A);
        assert_eq!(IsoClass::of_coefficient(1.0), IsoClass::H);
    }

    #[test]
    fn iso_classes_follow_the_geometric_mean() {
        // Ar ≈ 0.3948 Gd; classes four times apart.
        assert!((RoadClass::IsoA.roughness_coefficient_m3() / 16e-6 - 0.3948).abs() < 1e-4);
        let b = RoadClass::IsoB.roughness_coefficient_m3();
        let c = RoadClass::IsoC.roughness_coefficient_m3();
        assert!((c / b - 4.0).abs() < 1e-12);
    }

    #[test]
    fn the_profile_repeats_after_its_length_as_the_cosine_sum_does() {
        // docs/model.md §6's sum evaluated directly beyond the generated stretch (behind x0 and after
        // its end) against the profile: n_k = k/L makes the sum L-periodic.
        let s = short_road();
        let p = generate(&s).unwrap();
        for j in [-300i64, -1, 256, 257, 700] {
            let x = s.start_m + j as f64 * s.length_m / 256.0;
            assert!((cosine_sum(&s, x) - p.height_m(x)).abs() < 1e-12, "j = {j}");
        }
        // Across the seam the slope is the finite difference of the last and first points.
        let seam = s.start_m + s.length_m - 0.5 * p.spacing_m;
        let expected = (p.heights_m[0] - p.heights_m[255]) / p.spacing_m;
        assert!((p.slope(seam) - expected).abs() < 1e-12);
        assert!((p.period_m() - 32.0).abs() < 1e-12);
    }

    #[test]
    fn height_and_slope_together_are_each_alone_to_the_bit() {
        // A spacing that is not a power of two as well as the default's.
        for (length_m, points) in [(2048.0, 16384), (1000.0, 4096)] {
            let p = generate(&RoadSpec {
                length_m,
                points,
                ..spec(20e-6, 4)
            })
            .unwrap();
            for k in -3000..3000 {
                let x = k as f64 * 0.7317 - 60.0;
                let (h, r) = p.height_and_slope(x);
                assert_eq!(h.to_bits(), p.height_m(x).to_bits(), "{x}");
                assert_eq!(r.to_bits(), p.slope(x).to_bits(), "{x}");
            }
        }
    }
}

//! The road generator against its definition (docs/model.md §6): the one-sided PSD S(n) = Ar (n/n0)^-2.

use gustlimit::model::road::{N0_CYCLES_PER_M, RoadClass, RoadSpec, generate};
use rustfft::FftPlanner;
use rustfft::num_complex::Complex;

fn psd(ar: f64, n: f64) -> f64 {
    ar * (n / N0_CYCLES_PER_M).powi(-2)
}

#[test]
fn sample_variance_equals_the_integral_of_the_psd() {
    // Over its full length the sum of cosines on the DFT grid is orthogonal, so the sample
    // variance is Σ S(n_k) Δn up to the Nyquist term (whose mean square is cos²θ, not ½).
    let spec = RoadSpec {
        roughness_coefficient_m3: RoadClass::Good.roughness_coefficient_m3(),
        seed: 1,
        ..RoadSpec::default()
    };
    let p = generate(&spec).unwrap();
    let n = spec.points;
    let dn = 1.0 / spec.length_m;
    let mean = p.heights_m.iter().sum::<f64>() / n as f64;
    assert!(mean.abs() < 1e-12, "no DC term: mean {mean}");
    let var = p.heights_m.iter().map(|h| h * h).sum::<f64>() / n as f64;
    let expected: f64 = (1..n / 2)
        .map(|k| psd(spec.roughness_coefficient_m3, k as f64 * dn) * dn)
        .sum();
    let nyquist = 2.0 * psd(spec.roughness_coefficient_m3, 0.5 * n as f64 * dn) * dn;
    assert!(
        (var - expected).abs() <= nyquist + 1e-12 * expected,
        "variance {var} vs {expected}"
    );
}

#[test]
fn the_periodogram_recovers_the_psd_in_every_octave() {
    let spec = RoadSpec {
        roughness_coefficient_m3: RoadClass::Average.roughness_coefficient_m3(),
        seed: 11,
        ..RoadSpec::default()
    };
    let p = generate(&spec).unwrap();
    let n = spec.points;
    let dn = 1.0 / spec.length_m;
    let mut buf: Vec<Complex<f64>> = p.heights_m.iter().map(|h| Complex::new(*h, 0.0)).collect();
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    // One-sided estimate: S(n_k) ≈ 2 |R_k|² / (N² Δn).
    let mut k = 1;
    while k < n / 2 {
        let band = k..(2 * k).min(n / 2);
        let ratio: f64 = band
            .clone()
            .map(|j| {
                2.0 * buf[j].norm_sqr() / ((n * n) as f64 * dn) / psd(spec.roughness_coefficient_m3, j as f64 * dn)
            })
            .sum::<f64>()
            / band.len() as f64;
        assert!(
            (ratio - 1.0).abs() < 1e-9,
            "octave from n = {}: estimate / S = {ratio}",
            k as f64 * dn
        );
        k *= 2;
    }
}

#[test]
fn across_seeds_the_height_at_a_point_has_the_psd_variance() {
    // An ensemble check that does not lean on the DFT grid: 400 seeds, one point.
    let ar = RoadClass::VeryGood.roughness_coefficient_m3();
    let spec = RoadSpec {
        roughness_coefficient_m3: ar,
        points: 2048,
        length_m: 256.0,
        ..RoadSpec::default()
    };
    let dn = 1.0 / spec.length_m;
    let expected: f64 = (1..=spec.points / 2).map(|k| psd(ar, k as f64 * dn) * dn).sum();
    let seeds = 400;
    let var = (1..=seeds)
        .map(|seed| generate(&RoadSpec { seed, ..spec }).unwrap().height_m(37.3).powi(2))
        .sum::<f64>()
        / seeds as f64;
    // The sample variance of 400 Gaussian values is within ±3·sqrt(2/400) ≈ ±21 % nearly always.
    assert!(
        (var / expected - 1.0).abs() < 0.21,
        "ensemble variance {var} vs {expected}"
    );
}

#[test]
fn the_same_seed_gives_the_same_profile() {
    let spec = RoadSpec {
        roughness_coefficient_m3: 20e-6,
        seed: 42,
        ..RoadSpec::default()
    };
    assert_eq!(generate(&spec).unwrap(), generate(&spec).unwrap());
    let other = generate(&RoadSpec { seed: 43, ..spec }).unwrap();
    assert_ne!(generate(&spec).unwrap().heights_m, other.heights_m);
}

/// The periodogram of a profile against `expected(n)` over every octave (exact for a profile
/// made of fixed-amplitude cosines on the DFT grid).
fn periodogram_matches(spec: &RoadSpec, expected: impl Fn(f64) -> f64) -> Result<(), String> {
    let p = generate(spec).unwrap();
    let n = spec.points;
    let dn = 1.0 / spec.length_m;
    let mut buf: Vec<Complex<f64>> = p.heights_m.iter().map(|h| Complex::new(*h, 0.0)).collect();
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    for j in [1, 10, 204, 205, 1000, n / 2 - 1] {
        let estimate = 2.0 * buf[j].norm_sqr() / ((n * n) as f64 * dn);
        let ratio = estimate / expected(j as f64 * dn);
        if (ratio - 1.0).abs() > 1e-9 {
            return Err(format!("at n = {}: estimate / S = {ratio}", j as f64 * dn));
        }
    }
    Ok(())
}

#[test]
fn each_reading_of_the_road_classes_has_its_own_psd() {
    use gustlimit::api::Limits;
    use gustlimit::api::request::{RoadBlock, RoadClassName};
    use gustlimit::api::resolve::road;
    use std::f64::consts::PI;
    // The road classes as a request names them, resolved as the service resolves them, against
    // the PSD each reading defines (docs/model.md §6 revision 2), with the printed numbers typed here.
    let resolve = |class, coefficient| {
        let block = RoadBlock {
            class: Some(class),
            roughness_coefficient_m3: coefficient,
            ..RoadBlock::default()
        };
        let r = road(&block, None, &Limits::default()).unwrap();
        RoadSpec {
            roughness_coefficient_m3: r.roughness_coefficient_m3,
            seed: 5,
            ..RoadSpec::default()
        }
    };
    // The paper's classes: S(n) = (Ar/2π)·(n/n0)^−2 with the printed Ar.
    for (class, printed) in [
        (RoadClassName::Class(RoadClass::VeryGood), 5e-6),
        (RoadClassName::Class(RoadClass::Good), 20e-6),
        (RoadClassName::Class(RoadClass::Average), 80e-6),
    ] {
        let spec = resolve(class, None);
        periodogram_matches(&spec, |n| printed / (2.0 * PI) * (n * 2.0 * PI).powi(-2)).unwrap();
        // ... and not the literal one, 2π stronger.
        assert!(periodogram_matches(&spec, |n| printed * (n * 2.0 * PI).powi(-2)).is_err());
    }
    // ISO 8608: the class's geometric mean Gd = 16e-6·4^k m³ at n = 0.1 cycle/m, waviness 2.
    for (class, k) in [
        RoadClassName::Class(RoadClass::IsoA),
        RoadClassName::Class(RoadClass::IsoC),
        RoadClassName::Class(RoadClass::IsoH),
    ]
    .into_iter()
    .zip([0, 2, 7])
    {
        let gd = 16e-6 * 4f64.powi(k);
        periodogram_matches(&resolve(class, None), |n| gd * (n / 0.1).powi(-2)).unwrap();
    }
    // A custom coefficient is read literally.
    periodogram_matches(&resolve(RoadClassName::Custom, Some(20e-6)), |n| {
        20e-6 * (n * 2.0 * PI).powi(-2)
    })
    .unwrap();
}

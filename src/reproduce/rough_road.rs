//! The rough-road part of the reproduction: Table 2 (accident speeds over road seeds, under
//! both readings of the paper's classes, docs/model.md §6) and Fig. 6 on rough roads.

use super::*;

/// Table 2: the accident speed on rough roads over road seeds, under both readings of the classes.
pub(super) fn table_2_rough_roads(
    md: &mut String,
    seeds: u64,
    refs: &Reference,
    table3: &Table3,
) -> Result<(), ReproduceError> {
    let grid = SpeedGrid::default();
    // Table 2: roughness.
    md.put(format_args!("## Table 2: accident vehicle speed on rough roads\n"));
    md.put(format_args!("Normal suspension; mean ± standard deviation (and range) over road seeds 1–{seeds}, climb search (`auto`). \
         The class rows read the paper's classes as the paper computed them, 2π weaker than printed (docs/model.md §6: \
         the service's reading); the `literal` rows use the same roads with the printed Ar in the literal form (a custom \
         roughness coefficient), 2π rougher.\n"
    ));
    let classes = PAPER_CLASSES;
    gust_table_header(
        md,
        ["convention", "road"],
        &refs.accident_speed_smooth_road.gust_speeds_ms,
    );
    let mut class_means: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for c in CONVENTIONS {
        let smooth = table3_row(table3, c, 1.0);
        md.put(format_args!(
            "| `{}` | none | {} |",
            c.name(),
            smooth.iter().map(cell).collect::<Vec<_>>().join(" | ")
        ));
        for literal in [false, true] {
            for class in classes {
                let (cells, means) = class_row(
                    c,
                    class,
                    literal,
                    seeds,
                    &refs.accident_speed_smooth_road.gust_speeds_ms,
                    &grid,
                );
                let label = format!("{}{}", class.name(), if literal { ", literal" } else { "" });
                md.put(format_args!("| `{}` | {label} | {} |", c.name(), cells.join(" | ")));
                class_means.push((format!("{} {label}", c.name()), means));
            }
        }
    }
    md.push('\n');
    let exception_classes = rougher_is_lower(md, refs, table3, &class_means);
    shifts_from_the_smooth_road(md, table3, &class_means, &exception_classes);
    Ok(())
}

/// One row of Table 2: class `class` read as the service does, or `literal`ly, over road seeds
/// `1..=seeds` at each of `gusts_ms`; its cells, and each gust's (mean, standard error).
fn class_row(
    c: Convention,
    class: RoadClass,
    literal: bool,
    seeds: u64,
    gusts_ms: &[f64],
    grid: &SpeedGrid,
) -> (Vec<String>, Vec<(f64, f64)>) {
    let printed = class.printed_coefficient_m3();
    let cases: Vec<(u64, f64)> = (1..=seeds)
        .flat_map(|s| gusts_ms.iter().map(move |g| (s, *g)))
        .collect();
    let models: Vec<Model> = (1..=seeds)
        .into_par_iter()
        .map(|seed| {
            let s = if literal {
                setup(c, 1.0, RoadClassName::Custom, seed, Some(printed))
            } else {
                setup(c, 1.0, RoadClassName::Class(class), seed, None)
            };
            build(&s)
        })
        .collect();
    let results: Vec<(u64, f64, AccidentSpeed)> = cases
        .par_iter()
        .map(|(seed, g)| {
            (
                *seed,
                *g,
                accident_speed(&models[(*seed - 1) as usize], *g, grid, SearchMethod::Auto).expect("runs"),
            )
        })
        .collect();
    let mut cells = Vec::new();
    let mut means = Vec::new();
    for &g in gusts_ms {
        let v: Vec<f64> = results
            .iter()
            .filter(|r| r.1 == g)
            .map(|r| r.2.accident_speed_kmh.unwrap_or(f64::NAN))
            .collect();
        let (mean, sd) = mean_sd(&v);
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
        let o = results
            .iter()
            .filter(|r| r.1 == g && r.2.accident_type == Some(AccidentType::Overturning))
            .count();
        cells.push(format!("{mean:.1} ± {sd:.1} ({lo:.1}–{hi:.1}; {o}/{} o)", v.len()));
        means.push((mean, sd / (v.len() as f64).sqrt()));
    }
    (cells, means)
}

/// The check that a rougher road gives a lower mean accident speed, for each convention and
/// reading; returns the classes that break it somewhere.
fn rougher_is_lower(
    md: &mut String,
    refs: &Reference,
    table3: &Table3,
    class_means: &[(String, Vec<(f64, f64)>)],
) -> Vec<&'static str> {
    let classes = PAPER_CLASSES;
    let mut exception_classes: Vec<&str> = Vec::new();
    for c in CONVENTIONS {
        for suffix in ["", ", literal"] {
            let smooth = table3_row(table3, c, 1.0);
            // (mean, standard error) of the next-smoother road; the smooth road has no spread.
            let mut previous: Vec<(f64, f64)> = smooth
                .iter()
                .map(|a| (a.accident_speed_kmh.unwrap_or(f64::INFINITY), 0.0))
                .collect();
            let mut previous_name = "none";
            let mut exceptions = Vec::new();
            for class in classes {
                let key = format!("{} {}{suffix}", c.name(), class.name());
                let m = &class_means.iter().find(|(k, _)| *k == key).expect("computed").1;
                for (g, ((mean, se), (prev, prev_se))) in m.iter().zip(&previous).enumerate() {
                    if mean > prev {
                        exception_classes.push(class.name());
                        let se = (se * se + prev_se * prev_se).sqrt();
                        exceptions.push(format!(
                            "{} above {previous_name} at {} m/s by {:.1} km/h (standard error {se:.1})",
                            class.name(),
                            refs.accident_speed_smooth_road.gust_speeds_ms[g],
                            mean - prev
                        ));
                    }
                }
                previous = m.clone();
                previous_name = class.name();
            }
            md.put(format_args!(
                "* Rougher road → lower mean accident speed, `{}`{suffix}: {}.",
                c.name(),
                verdict(
                    "holds at every gust speed (none > very good > good > average)",
                    "holds except",
                    &exceptions,
                    "; "
                )
            ));
        }
    }
    exception_classes
}

/// How far each rough-road class moves the mean accident speed from the smooth road (Table 3),
/// against the paper's shifts.
fn shifts_from_the_smooth_road(
    md: &mut String,
    table3: &Table3,
    class_means: &[(String, Vec<(f64, f64)>)],
    exception_classes: &[&str],
) {
    // How far each class moves the mean accident speed from the smooth road, over the gusts.
    let mut shifts = Vec::new();
    for c in CONVENTIONS {
        let smooth = table3_row(table3, c, 1.0);
        for suffix in ["", ", literal"] {
            for class in PAPER_CLASSES {
                let key = format!("{} {}{suffix}", c.name(), class.name());
                let m = &class_means.iter().find(|(k, _)| *k == key).expect("computed").1;
                let d: Vec<f64> = m
                    .iter()
                    .zip(smooth.iter())
                    .map(|((mean, _), a)| mean - a.accident_speed_kmh.unwrap_or(f64::NAN))
                    .collect();
                let (lo, hi) = d
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
                shifts.push(format!("`{}` {}{suffix}: {lo:+.1} to {hi:+.1}", c.name(), class.name()));
            }
        }
    }
    md.put(format_args!("\nMean accident speed minus the smooth road's, least to most over the seven gusts (km/h): {}.\n\n\
         On a rough road the accident speed depends on where the road's excitation stands at the moment of gust entry, so a \
         single seed says little: judge a road class by many seeds.{}\n",
        shifts.join("; "),
        if !exception_classes.is_empty() && exception_classes.iter().all(|c| *c == "very_good") {
            " The exceptions above are all on the very good road, which moves the mean by little either way."
        } else {
            ""
        }
    ));
}

/// Fig. 6 on rough roads: the drop of the lowest tyre-2 contact force.
pub(super) fn fig_6_rough_roads(
    md: &mut String,
    figures: &Path,
    refs: &Reference,
    sims: &[(Convention, Simulation)],
) -> Result<(), ReproduceError> {
    // Fig. 6 on rough roads: the drop of the lowest tyre-2 force.
    md.put(format_args!("\n## Roughness and the lowest contact force (Fig. 6)\n"));
    md.put(format_args!("Drop of the lowest tyre-2 contact force in the window against the smooth road, 40 km/h, 20 m/s, normal suspension, \
         `physical`: mean and root-mean-square over road seeds 1–8 and over seeds 1–160, with the printed Ar read literally and \
         as the paper computed it (Ar/2π, the service's reading). The paper's Fig. 6 shows 0.1, 0.7 and 2.7 kN; the reference \
         implementation of docs/model.md §6 reports 1.3, 3.1, 6.8 kN (literal) and 0.4, 1.0, 2.4 kN (Ar/2π) over its 8 seeds, and \
         over 100 seeds a mean drop of 0.53, 1.70, 4.83 kN (literal) and 0.12, 0.36, 1.17 kN (Ar/2π).\n"
    ));
    let smooth_min = sims[0].1.summary.min_contact_force_kn[1];
    md.put(format_args!("| road | literal: mean, 8 seeds | literal: rms, 8 | literal: mean, 160 | literal: rms, 160 | Ar/2π: mean, 8 | Ar/2π: rms, 8 | Ar/2π: mean, 160 | Ar/2π: rms, 160 | paper |"
    ));
    md.put(format_args!("|---|---|---|---|---|---|---|---|---|---|"));
    let mut fig6r = Chart {
        title: "Tyre 2 contact force on rough roads, seed 1, 40 km/h, 20 m/s".into(),
        x_label: "time after gust entry (s)".into(),
        y_label: "contact force (kN)".into(),
        x_markers: vec![(0.0, "gust entry".into())],
        ..Default::default()
    };
    let trace = |sim: &Simulation| -> Vec<(f64, f64)> {
        sim.histories
            .time_s
            .iter()
            .zip(&sim.histories.contact_forces_kn[1])
            .map(|(t, f)| (*t, *f))
            .collect()
    };
    fig6r.lines.push(Line {
        label: "smooth".into(),
        points: trace(&sims[0].1),
        dashed: false,
        color: None,
        ..Default::default()
    });
    // Summed |ours − paper| over the three roads: [Ar mean, Ar rms, Ar/2π mean, Ar/2π rms] over 8 seeds.
    let mut miss = [0.0f64; 4];
    let drops = &refs.paper_printed.fig6_lowest_force_drop_kn;
    for (class, paper) in PAPER_CLASSES.iter().zip([drops.very_good, drops.good, drops.average]) {
        let mut cells = Vec::new();
        for divisor in [1.0, 2.0 * std::f64::consts::PI] {
            let drops: Vec<f64> = (1..=160u64)
                .into_par_iter()
                .map(|seed| {
                    let s = setup(
                        Convention::Physical,
                        1.0,
                        RoadClassName::Custom,
                        seed,
                        Some(class.printed_coefficient_m3() / divisor),
                    );
                    smooth_min
                        - build(&s)
                            .simulate(40.0, 20.0, Recording::default())
                            .expect("runs")
                            .summary
                            .min_contact_force_kn[1]
                })
                .collect();
            for n in [8, 160] {
                let d = &drops[..n];
                let mean = d.iter().sum::<f64>() / n as f64;
                let rms = (d.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
                cells.push(format!("{mean:.1} | {rms:.1}"));
                if n == 8 {
                    let base = if divisor == 1.0 { 0 } else { 2 };
                    miss[base] += (mean - paper).abs();
                    miss[base + 1] += (rms - paper).abs();
                }
            }
        }
        md.put(format_args!("| {} | {} | {paper} |", class.name(), cells.join(" | ")));
        let sim = build(&setup(Convention::Physical, 1.0, RoadClassName::Class(*class), 1, None))
            .simulate(40.0, 20.0, Recording::default())
            .expect("runs");
        fig6r.lines.push(Line {
            label: class.name().replace('_', " "),
            points: trace(&sim),
            dashed: false,
            color: None,
            ..Default::default()
        });
    }
    md.put(format_args!("\nThe change of the lowest force has both signs from seed to seed (the road may be lifting or pressing the tyre when the \
         gust arrives), so its mean is much smaller than its typical size. The reference's figures lie close to our \
         root-mean-square drop; our mean drop is smaller. Our phases come from our own portable generator, so our seeds are not \
         the reference's roads and only the statistics can be compared. Summed over the three roads, our 8-seed figures miss \
         the paper's by {:.1} (mean) and {:.1} kN (rms) read literally, and by {:.1} and {:.1} kN read as Ar/2π: {}. This is \
         one of the three reasons docs/model.md §6 gives for reading the paper's classes as the paper computed them; \
         the ISO 8608 classes and custom coefficients keep the literal form, and a user who wants the literal reading of a \
         paper class passes `road: {{class: \"custom\", roughness_coefficient_m3: Ar}}` with the printed Ar.\n",
        miss[0],
        miss[1],
        miss[2],
        miss[3],
        if miss[2] < miss[0] && miss[3] < miss[1] {
            "the Ar/2π roads lie closer to the paper's trend by either measure, so the paper's roughness acted more weakly than the literal form gives"
        } else {
            "neither definition lies closer to the paper's trend by both measures"
        }
    ));
    write_file(figures.join("fig6_rough_roads.svg"), fig6r.to_svg(860, 480)?)?;
    md.put(format_args!("![tyre 2 on rough roads](figures/fig6_rough_roads.svg)"));
    Ok(())
}

//! The smooth-road part of the reproduction: natural frequencies and static loads (docs/model.md §3,
//! §4), the time histories of Figs. 5–8, Table 3 and its trend with Figs. 9–10.

use super::*;

/// The natural frequencies of systems No. 1–5 and the static tyre loads (docs/model.md §3, §4).
pub(super) fn frequencies_and_static_loads(md: &mut String, refs: &Reference) -> Result<(), ReproduceError> {
    // Natural frequencies and static loads.
    md.put(format_args!(
        "## Natural frequencies and static loads (docs/model.md §3, §4)\n"
    ));
    md.put(format_args!(
        "| system | scale | lateral, ours (Hz) | lateral, paper | vertical, ours (Hz) | vertical, paper |"
    ));
    md.put(format_args!("|---|---|---|---|---|---|"));
    let paper = &refs.paper_printed.natural_frequencies_hz;
    for (i, scale) in refs.natural_frequencies_hz.suspension_scales.iter().enumerate() {
        let s = setup(Convention::Physical, *scale, RoadClassName::NONE, 1, None);
        let model = build(&s);
        let f = natural_frequencies(model.system())?;
        md.put(format_args!(
            "| No. {} | {scale}× | {:.2} | {:.2} | {:.2} | {:.2} |",
            i + 1,
            f.first_lateral_hz,
            paper.lateral_tyres_held[i],
            f.first_vertical_hz,
            paper.vertical[i]
        ));
    }
    let model = build(&setup(Convention::Physical, 1.0, RoadClassName::NONE, 1, None));
    let loads: Vec<String> = model
        .system()
        .contacts
        .iter()
        .map(|c| format!("{:.3}", c.static_load_n / 1000.0))
        .collect();
    md.put(format_args!("\nThe paper prints 18.60 Hz for No. 1's vertical mode; the matrices give 18.06 (ten times No. 4's 1.806 Hz, as a \
         100× scale of every spring must), so we read 18.60 as a transposition. Static tyre loads from equilibrium under \
         gravity (tyres 1–4): {} kN (paper: {} front, {} rear).\n",
        loads.join(", "),
        refs.paper_printed.static_tyre_loads_kn.front,
        refs.paper_printed.static_tyre_loads_kn.rear
    ));
    Ok(())
}

/// The time histories at 40 km/h in a 20 m/s gust, against the paper and the reference (Figs. 5–8).
pub(super) fn time_histories(
    md: &mut String,
    figures: &Path,
    refs: &Reference,
) -> Result<Vec<(Convention, Simulation)>, ReproduceError> {
    // Time histories.
    md.put(format_args!(
        "## Time histories at 40 km/h in a 20 m/s gust (Figs. 5–8)\n"
    ));
    md.put(format_args!(
        "Normal suspension, smooth road, at the end of the 0.5 s window (the paper's t = 5.0 s).\n"
    ));
    let sims: Vec<(Convention, Simulation)> = CONVENTIONS
        .iter()
        .map(|c| {
            let m = build(&setup(*c, 1.0, RoadClassName::NONE, 1, None));
            (*c, m.simulate(40.0, 20.0, Recording::default()).expect("runs"))
        })
        .collect();
    md.put(format_args!(
        "| quantity | paper | reference `physical` | ours `physical` | reference `xu-guo-2003` | ours `xu-guo-2003` |"
    ));
    md.put(format_args!("|---|---|---|---|---|---|"));
    let (p, x) = (&sims[0].1, &sims[1].1);
    let paper = &refs.paper_printed.time_history_40kmh_20ms_normal_smooth_end_of_window;
    let th = &refs.time_history_40kmh_20ms_normal_smooth_end_of_window;
    let (rp, rx) = (&th.physical, &th.xu_guo_2003);
    // Quantity, the paper's printed value (it prints no roll), the reference's two conventions,
    // and the series of ours.
    let at_the_end = [
        ("Yv (m)", Some(paper.yv_m), [rp.yv_m, rx.yv_m], YV),
        (
            "Ys front axle (m)",
            Some(paper.ys_front_m),
            [rp.ys_front_m, rx.ys_front_m],
            YS_FRONT,
        ),
        ("Yc1 (m)", Some(paper.yc1_m), [rp.yc1_m, rx.yc1_m], YC1),
        ("yaw ψv (rad)", Some(paper.yaw_rad), [rp.yaw_rad, rx.yaw_rad], YAW),
        ("roll φv (rad)", None, [rp.roll_rad, rx.roll_rad], ROLL),
    ];
    let mut rows = Vec::new();
    for (name, paper, reference, which) in at_the_end {
        rows.push((name, paper, reference, [at_end(p, which)?, at_end(x, which)?]));
    }
    rows.push((
        "peak \\|Zv\\| (mm)",
        Some(paper.peak_abs_zv_mm),
        [rp.peak_abs_zv_m * 1000.0, rx.peak_abs_zv_m * 1000.0],
        [p.summary.peak_abs_zv_m * 1000.0, x.summary.peak_abs_zv_m * 1000.0],
    ));
    for (name, paper, reference, ours) in rows {
        md.put(format_args!(
            "| {name} | {} | {} | {:.4} | {} | {:.4} |",
            paper.map_or("–".to_string(), printed),
            printed(reference[0]),
            ours[0],
            printed(reference[1]),
            ours[1]
        ));
    }
    let forces = |f: &[f64]| f.iter().map(|f| format!("{f:.3}")).collect::<Vec<_>>().join(", ");
    md.put(format_args!(
        "| min Fv tyres 1–4 (kN) | {} (tyre {}) | {} | {} | {} | {} |\n",
        paper.lowest_contact_force_kn,
        paper.lowest_contact_force_tyre,
        forces(&rp.min_contact_force_kn),
        forces(&p.summary.min_contact_force_kn),
        forces(&rx.min_contact_force_kn),
        forces(&x.summary.min_contact_force_kn)
    ));
    figs_5_to_8(md, figures, refs, &sims)?;
    Ok(sims)
}

/// Figs. 5–8: the time histories drawn, and how far the peaks are from the paper's printed values.
fn figs_5_to_8(
    md: &mut String,
    figures: &Path,
    refs: &Reference,
    sims: &[(Convention, Simulation)],
) -> Result<(), ReproduceError> {
    let (p, x) = (&sims[0].1, &sims[1].1);
    // Relative differences from the paper's printed values, computed rather than typed.
    let th = &refs.paper_printed.time_history_40kmh_20ms_normal_smooth_end_of_window;
    let paper_values = [
        ("Yv", YV, th.yv_m),
        ("Ys front", YS_FRONT, th.ys_front_m),
        ("Yc1", YC1, th.yc1_m),
        ("yaw", YAW, th.yaw_rad),
    ];
    let differences = [("physical", p), ("xu-guo-2003", x)]
        .iter()
        .map(|(tag, sim)| {
            let parts = paper_values
                .iter()
                .map(|(label, which, paper)| {
                    Ok(format!(
                        "{label} {:+.0} %",
                        (at_end(sim, *which)? / paper - 1.0) * 100.0
                    ))
                })
                .collect::<Result<Vec<String>, ReproduceError>>()?;
            Ok(format!("`{tag}`: {}", parts.join(", ")))
        })
        .collect::<Result<Vec<String>, ReproduceError>>()?;
    md.put(format_args!("Under `xu-guo-2003` the unloading tyres are 3 and 4, so the paper's \"tyre 2\" is our tyre 4. Against the paper's printed \
         values: {}. These are the differences the independent reference implementation shows too: they come from the model \
         as specified (the paper prints neither its sideslip coefficient nor a legible sign figure; docs/model.md §7–§8).\n",
        differences.join("; ")
    ));
    let pairs: Vec<(&str, &Simulation)> = vec![("physical", p), ("xu-guo-2003", x)];
    let charts = [
        (
            "fig5_lateral_displacements.svg",
            history_chart(
                "Fig. 5: lateral displacements, 40 km/h, 20 m/s gust",
                "displacement (m)",
                &pairs,
                &[
                    (YV, "Yv body", 1.0),
                    (YS_FRONT, "Ys front axle", 1.0),
                    (YC1, "Yc1 tyre", 1.0),
                ],
            )?,
        ),
        (
            "fig6_contact_forces.svg",
            history_chart(
                "Fig. 6: vertical contact forces, 40 km/h, 20 m/s gust",
                "contact force (kN)",
                &pairs,
                &[
                    (Series::ContactForce(Corner::One), "tyre 1", 1.0),
                    (Series::ContactForce(Corner::Two), "tyre 2", 1.0),
                    (Series::ContactForce(Corner::Three), "tyre 3", 1.0),
                    (Series::ContactForce(Corner::Four), "tyre 4", 1.0),
                ],
            )?,
        ),
        (
            "fig7_vertical_displacement.svg",
            history_chart(
                "Fig. 7: body vertical displacement, 40 km/h, 20 m/s gust",
                "Zv (mm)",
                &pairs,
                &[(ZV, "Zv", 1000.0)],
            )?,
        ),
        (
            "fig8_yaw_and_roll.svg",
            history_chart(
                "Fig. 8: body yaw and roll, 40 km/h, 20 m/s gust",
                "angle (rad)",
                &pairs,
                &[(YAW, "yaw ψv", 1.0), (ROLL, "roll φv", 1.0)],
            )?,
        ),
    ];
    for (file, chart) in &charts {
        write_file(figures.join(file), chart.to_svg(860, 480)?)?;
        md.put(format_args!("![{}](figures/{file})\n", chart.title));
    }
    Ok(())
}

/// Table 3: the accident speed on a smooth road for every system and gust, and Figs. 9–10.
pub(super) fn table_3_smooth_road(md: &mut String, figures: &Path, refs: &Reference) -> Result<Table3, ReproduceError> {
    let grid = SpeedGrid::default();
    // Table 3.
    md.put(format_args!("## Table 3: accident vehicle speed on a smooth road\n"));
    md.put(format_args!(
        "Accident speed (km/h) and type (o overturning, s sideslip, r rotation) on the 2.5 km/h grid, climb search.\n"
    ));
    let mut table3: Table3 = Vec::new();
    for c in CONVENTIONS {
        for &scale in &refs.natural_frequencies_hz.suspension_scales {
            let m = build(&setup(c, scale, RoadClassName::NONE, 1, None));
            let row: Vec<AccidentSpeed> = refs
                .accident_speed_smooth_road
                .gust_speeds_ms
                .par_iter()
                .map(|g| accident_speed(&m, *g, &grid, SearchMethod::Climb).expect("runs"))
                .collect();
            table3.push((c, scale, row));
        }
    }
    gust_table_header(
        md,
        ["source", "suspension"],
        &refs.accident_speed_smooth_road.gust_speeds_ms,
    );
    for (scale, row) in refs.accident_speed_smooth_road.paper_table3() {
        md.put(format_args!(
            "| paper | {scale}× | {} |",
            row.iter()
                .map(|(v, t)| format!("{v:.1} {}", t.code()))
                .collect::<Vec<_>>()
                .join(" | ")
        ));
    }
    for (c, scale, row) in &table3 {
        md.put(format_args!(
            "| ours, `{}` | {scale}× | {} |",
            c.name(),
            row.iter().map(cell).collect::<Vec<_>>().join(" | ")
        ));
    }
    // Differences from the paper.
    md.push('\n');
    for c in CONVENTIONS {
        let mut miss = Vec::new();
        let mut types = 0;
        for (scale, paper) in refs.accident_speed_smooth_road.paper_table3() {
            let ours = table3_row(&table3, c, scale);
            for (o, (v, t)) in ours.iter().zip(paper) {
                miss.push((o.accident_speed_kmh.unwrap_or(f64::NAN) - v).abs());
                types += usize::from(o.accident_type != Some(*t));
            }
        }
        let (mean, _) = mean_sd(&miss);
        md.put(format_args!("* `{}` against the paper's 14 points: mean |difference| {mean:.1} km/h, largest {:.1} km/h, {types} accident types differ.",
            c.name(),
            miss.iter().cloned().fold(0.0, f64::max)
        ));
    }
    // Ours minus the paper, point by point, with a mark where the accident type differs.
    md.put(format_args!(
        "\nOurs minus the paper (km/h; `*` where the accident type differs):\n"
    ));
    gust_table_header(
        md,
        ["convention", "suspension"],
        &refs.accident_speed_smooth_road.gust_speeds_ms,
    );
    for c in CONVENTIONS {
        for (scale, paper) in refs.accident_speed_smooth_road.paper_table3() {
            let ours = table3_row(&table3, c, scale);
            let cells: Vec<String> = ours
                .iter()
                .zip(paper)
                .map(|(o, (v, t))| {
                    let d = o.accident_speed_kmh.unwrap_or(f64::NAN) - v;
                    let mark = if o.accident_type == Some(*t) { "" } else { "*" };
                    format!("{d:+.1}{mark}")
                })
                .collect();
            md.put(format_args!("| `{}` | {scale}× | {} |", c.name(), cells.join(" | ")));
        }
    }
    md.put(format_args!("\nWhy they differ: the paper's sign figure did not survive, and no single sign convention reproduces all of its \
         Table 3 (docs/model.md §8); `xu-guo-2003` is the convention closest to it. Doubling every damper roughly halves the miss \
         (docs/model.md §8), which hints that the paper's damping differed from its printed Table 1; we keep Table 1 as printed. \
         `physical` applies every load in its physical sense and is the one for decisions.\n"
    ));
    trend_and_figs_9_10(md, figures, refs, &table3)?;
    Ok(table3)
}

/// Table 3's trend (a softer suspension never raises the accident speed) and Figs. 9–10.
fn trend_and_figs_9_10(
    md: &mut String,
    figures: &Path,
    refs: &Reference,
    table3: &Table3,
) -> Result<(), ReproduceError> {
    // Trend: softer suspension → accident speed non-increasing.
    for c in CONVENTIONS {
        let mut violations = Vec::new();
        for (g, gust) in refs.accident_speed_smooth_road.gust_speeds_ms.iter().enumerate() {
            let speeds: Vec<f64> = refs
                .natural_frequencies_hz
                .suspension_scales
                .iter()
                .map(|s| {
                    table3
                        .iter()
                        .find(|(cc, ss, _)| *cc == c && ss == s)
                        .expect("computed")
                        .2[g]
                        .accident_speed_kmh
                        .unwrap_or(f64::INFINITY)
                })
                .collect();
            for w in speeds.windows(2) {
                if w[1] > w[0] {
                    violations.push(format!("{gust} m/s ({:.1} → {:.1})", w[0], w[1]));
                }
            }
        }
        md.put(format_args!(
            "* Softer suspension → accident speed non-increasing, `{}`: {}.",
            c.name(),
            verdict("holds at every gust speed", "violated at", &violations, ", ")
        ));
    }
    let mut fig9 = Chart {
        title: "Accident vehicle speed against gust speed, smooth road (cf. Figs. 9-10)".into(),
        x_label: "gust speed (m/s)".into(),
        y_label: "accident vehicle speed (km/h)".into(),
        ..Default::default()
    };
    for (c, scale, row) in table3 {
        fig9.lines.push(Line {
            label: format!("{scale}× {}", c.name()),
            points: refs
                .accident_speed_smooth_road
                .gust_speeds_ms
                .iter()
                .zip(row)
                .filter_map(|(g, a)| a.accident_speed_kmh.map(|v| (*g, v)))
                .collect(),
            dashed: *c != Convention::Physical,
            color: None,
            // The accident type at each point, as the paper marks it.
            marks: refs
                .accident_speed_smooth_road
                .gust_speeds_ms
                .iter()
                .zip(row)
                .filter_map(|(g, a)| Some((*g, a.accident_speed_kmh?, crate::api::render::mark_of(a.accident_type?))))
                .collect(),
        });
    }
    fig9.mark_legend = crate::api::render::accident_legend();
    fig9.legend = crate::plot::Corner::LowerLeft;
    fig9.lines.retain(|l| !l.points.is_empty());
    // Six lines are legible; keep the rigid and normal systems of both conventions plus 0.5×.
    fig9.lines
        .retain(|l| ["100×", "1×", "0.5×"].iter().any(|p| l.label.starts_with(p)));
    write_file(figures.join("accident_speed_smooth.svg"), fig9.to_svg(860, 480)?)?;
    md.put(format_args!(
        "\n![accident speed against gust speed](figures/accident_speed_smooth.svg)\n"
    ));
    Ok(())
}

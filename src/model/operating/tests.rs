//! The rule of time, on hand-written tables and timelines.

use super::*;

fn limit(kmh: f64) -> Posting {
    Posting {
        status: LimitStatus::Restricted,
        limit: Some(kmh),
        limit_kmh: Some(kmh),
        safe_speed_kmh: Some(kmh),
    }
}

const OPEN: Posting = Posting {
    status: LimitStatus::Open,
    limit: None,
    limit_kmh: None,
    safe_speed_kmh: None,
};

/// Bands up to 10, 15, 20 m/s: open, 60, 40; one sector.
fn table() -> SiteTable {
    SiteTable {
        band_tops_ms: vec![10.0, 15.0, 20.0],
        sector_deg: 90.0,
        classes: vec![vec![vec![OPEN, limit(60.0), limit(40.0)]]],
    }
}

const RULE: Hysteresis = Hysteresis {
    hold_s: 1200.0,
    margin_ms: 2.0,
    stale_after_s: 600.0,
    tighten: None,
    relax: None,
};

fn at(time_s: f64, gust_ms: f64) -> Reading {
    Reading {
        time_s,
        gust_ms,
        deck_angle_deg: 90.0,
    }
}

#[test]
fn bands_and_sectors_are_cut_as_documented() {
    let mut t = table();
    assert_eq!(t.band(10.0), 0);
    assert_eq!(t.band(10.01), 1);
    assert_eq!(t.band(25.0), 3);
    assert_eq!(t.demanded(0, 25.0, 90.0), CLOSED);
    t.sector_deg = 30.0;
    assert_eq!(t.sectors(), 3);
    for (angle, sector) in [
        (0.0, 0),
        (30.0, 0),
        (31.0, 1),
        (90.0, 2),
        (100.0, 2),
        (179.0, 0),
        (-45.0, 1),
        (250.0, 2),
    ] {
        assert_eq!(t.sector(angle), sector, "{angle}°");
    }
}

#[test]
fn steps_run_from_the_least_strict_to_closed() {
    let steps = table().steps(0);
    assert_eq!(steps, vec![OPEN, limit(60.0), limit(40.0), CLOSED]);
}

#[test]
fn a_gust_tightens_at_once_and_relaxes_after_the_hold() {
    let t = table();
    let mut readings = vec![at(0.0, 5.0), at(60.0, 18.0)];
    readings.extend([120.0, 420.0, 720.0, 1020.0, 1320.0].map(|t| at(t, 12.0)));
    readings.push(at(1380.0, 7.0));
    let a = advance(&t, &RULE, &State::default(), &readings).unwrap();
    // 18 m/s at 60 s: open → 40 at once. 12 m/s (+2 = 14, band 60) is clear of 40's band from
    // 120 s; after 1200 s (at 1320 s) it relaxes to 60. 7 m/s (+2 = 9, open) starts the next hold.
    let got: Vec<(usize, Posting, Posting)> = a.changes.iter().map(|c| (c.reading, c.from, c.to)).collect();
    assert_eq!(got, vec![(1, OPEN, limit(40.0)), (6, limit(40.0), limit(60.0))]);
    assert_eq!(a.in_force[0], limit(60.0));
    assert_eq!(a.state.classes[0].clear_since_s, Some(1380.0));
}

#[test]
fn a_gust_within_the_margin_of_the_band_is_not_clear() {
    let t = table();
    // 14 m/s + 2 = 16 m/s: still the 40 band; no relaxation however long.
    let readings: Vec<Reading> = (0..40)
        .map(|i| at(i as f64 * 60.0, if i == 0 { 19.0 } else { 14.0 }))
        .collect();
    let a = advance(&t, &RULE, &State::default(), &readings).unwrap();
    assert_eq!(a.changes.len(), 1);
    assert_eq!(a.in_force[0], limit(40.0));
}

#[test]
fn a_stale_gap_restarts_the_hold() {
    let t = table();
    // Clear from 60 s, then nothing for 1000 s (> 600 s stale): the hold restarts at 1060 s.
    let readings = [
        at(0.0, 18.0),
        at(60.0, 5.0),
        at(1060.0, 5.0),
        at(2200.0, 5.0),
        at(2260.0, 5.0),
    ];
    let a = advance(&t, &RULE, &State::default(), &readings).unwrap();
    assert_eq!(a.stale, vec![false, false, true, true, false]);
    // 1060 s stale → hold starts at 1060; 2200 also follows a stale gap (1140 s) → restarts;
    // 2260 − 2200 < 1200: still 40.
    assert_eq!(a.changes.len(), 1);
    assert_eq!(a.in_force[0], limit(40.0));
}

#[test]
fn a_record_s_readings_stand_until_the_next_and_its_spacing_is_not_stale() {
    let (d, median) = durations_s(&[0.0, 3600.0, 7200.0, 18000.0]);
    assert_eq!(median, 3600.0);
    assert_eq!(d, vec![3600.0, 3600.0, 10800.0, 3600.0]);
    assert_eq!(for_a_record(RULE, 3600.0).stale_after_s, 5400.0);
    assert_eq!(for_a_record(RULE, 60.0).stale_after_s, RULE.stale_after_s);
    assert_eq!(deck_angle_deg(330.0, 60.0), 90.0);
    assert_eq!(deck_angle_deg(150.0, 60.0), 270.0);
}

#[test]
fn a_weibull_climate_puts_its_closed_form_hours_in_each_band() {
    // One sector, k = 1 (exponential), c = 10 m/s, G = 1: P(U in (a, b]) = e^(−a/10) − e^(−b/10).
    let t = table();
    let sector = WeibullSector {
        direction_from_deg: 330.0,
        share: 3.0,
        k: 1.0,
        c_ms: 10.0,
    };
    let hours = climate_hours(&t, 60.0, 1.0, &[sector]);
    let e = |u: f64| (-u / 10.0f64).exp();
    let expected = [
        (OPEN, 8760.0 * (1.0 - e(10.0))),
        (limit(60.0), 8760.0 * (e(10.0) - e(15.0))),
        (limit(40.0), 8760.0 * (e(15.0) - e(20.0))),
        (CLOSED, 8760.0 * e(20.0)),
    ];
    assert_eq!(hours[0].len(), 4);
    for ((p, h), (q, g)) in hours[0].iter().zip(expected) {
        assert_eq!(*p, q);
        assert!((h - g).abs() < 1e-9, "{p:?}: {h} vs {g}");
    }
}

#[test]
fn readings_out_of_order_are_refused() {
    let t = table();
    let e = advance(&t, &RULE, &State::default(), &[at(10.0, 5.0), at(5.0, 5.0)]).unwrap_err();
    assert_eq!(
        e,
        OperatingError::OutOfOrder {
            index: 1,
            time_s: 5.0,
            previous_s: 10.0
        }
    );
}

#[test]
fn feeding_in_pieces_equals_feeding_at_once() {
    let t = table();
    let readings: Vec<Reading> = (0..200)
        .map(|i| at(i as f64 * 90.0, 5.0 + 15.0 * ((i as f64) * 0.13).sin().abs()))
        .collect();
    let whole = advance(&t, &RULE, &State::default(), &readings).unwrap();
    let mut state = State::default();
    let mut changes = 0;
    for chunk in readings.chunks(7) {
        let a = advance(&t, &RULE, &state, chunk).unwrap();
        changes += a.changes.len();
        state = a.state;
    }
    assert_eq!(state, whole.state);
    assert_eq!(changes, whole.changes.len());
}

/// The Severn Bridge's way: 6 readings within 10 minutes tighten; no gust above the first
/// band's top (10 m/s here) for 30 minutes lifts.
const SEVERN: Hysteresis = Hysteresis {
    tighten: Some(CountTrigger {
        count: 6,
        window_s: 600.0,
    }),
    relax: Some(RelaxRule {
        below_ms: 10.0,
        hold_s: 1800.0,
    }),
    ..RULE
};

fn changes(a: &Advance) -> Vec<(usize, Posting, Posting)> {
    a.changes.iter().map(|c| (c.reading, c.from, c.to)).collect()
}

#[test]
fn a_count_trigger_tightens_on_the_sixth_reading_in_the_window_not_the_fifth() {
    let t = table();
    // 12 m/s (the 60 band) every minute from 60 s: the sixth is at 360 s.
    let mut readings = vec![at(0.0, 5.0)];
    readings.extend((1..=5).map(|i| at(60.0 * i as f64, 12.0)));
    let five = advance(&t, &SEVERN, &State::default(), &readings).unwrap();
    assert!(five.changes.is_empty());
    assert_eq!(five.in_force[0], OPEN);
    readings.push(at(360.0, 12.0));
    let six = advance(&t, &SEVERN, &State::default(), &readings).unwrap();
    assert_eq!(changes(&six), vec![(6, OPEN, limit(60.0))]);
}

#[test]
fn exceedances_further_apart_than_the_window_do_not_add_up() {
    let t = table();
    // Every 200 s: at most four fall within any 600 s (0, 200, 400, 600).
    let mut readings: Vec<Reading> = (0..6).map(|i| at(200.0 * i as f64, 12.0)).collect();
    let a = advance(&t, &SEVERN, &State::default(), &readings).unwrap();
    assert!(a.changes.is_empty());
    // Then 1100, 1150 and 1180 s: 600 to 1180 holds six (580 s apart), on the last.
    readings.extend([at(1100.0, 12.0), at(1150.0, 12.0)]);
    assert!(
        advance(&t, &SEVERN, &State::default(), &readings)
            .unwrap()
            .changes
            .is_empty()
    );
    readings.push(at(1180.0, 12.0));
    let a = advance(&t, &SEVERN, &State::default(), &readings).unwrap();
    assert_eq!(changes(&a), vec![(8, OPEN, limit(60.0))]);
}

#[test]
fn a_count_trigger_puts_in_force_the_strictest_posting_demanded_that_often() {
    let t = table();
    // Six readings demanding at least 60 km/h, three of them 40 km/h (18 m/s): 60 km/h.
    let gusts = [12.0, 18.0, 12.0, 18.0, 12.0, 18.0];
    let mut readings: Vec<Reading> = gusts.iter().enumerate().map(|(i, g)| at(30.0 * i as f64, *g)).collect();
    let a = advance(&t, &SEVERN, &State::default(), &readings).unwrap();
    assert_eq!(changes(&a), vec![(5, OPEN, limit(60.0))]);
    // Three more at 18 m/s: six demanding 40 km/h within the window, on the last.
    readings.extend((6..9).map(|i| at(30.0 * i as f64, 18.0)));
    let a = advance(&t, &SEVERN, &State::default(), &readings).unwrap();
    assert_eq!(changes(&a), vec![(5, OPEN, limit(60.0)), (8, limit(60.0), limit(40.0))]);
    // What the state keeps is bounded: at most six per step.
    assert!(
        a.state.classes[0].pending.len() <= 6 * 3,
        "{:?}",
        a.state.classes[0].pending
    );
}

#[test]
fn a_relax_rule_lifts_after_thirty_minutes_clear_and_not_a_second_before() {
    let t = table();
    // Six readings at 18 m/s (the 40 band) tighten to 40 at 50 s; then 9 m/s (at or below
    // 10 m/s) from 60 s. The run is clear from 60 s, so 1860 s lifts straight to open.
    let mut readings: Vec<Reading> = (0..6).map(|i| at(10.0 * i as f64, 18.0)).collect();
    readings.extend((0..=30).map(|i| at(60.0 + 60.0 * i as f64, 9.0)));
    let a = advance(&t, &SEVERN, &State::default(), &readings).unwrap();
    let last = readings.len() - 1;
    assert_eq!(readings[last].time_s, 1860.0);
    assert_eq!(changes(&a), vec![(5, OPEN, limit(40.0)), (last, limit(40.0), OPEN)]);
    // One reading short (1859 s): still 40.
    readings[last].time_s = 1859.0;
    let a = advance(&t, &SEVERN, &State::default(), &readings).unwrap();
    assert_eq!(a.in_force[0], limit(40.0));
    // A gust of 11 m/s at 1020 s breaks the run: it starts again at 1080 s.
    readings[last].time_s = 1860.0;
    let mut broken = readings.clone();
    let i = broken.iter().position(|r| r.time_s == 1020.0).unwrap();
    broken[i].gust_ms = 11.0;
    let a = advance(&t, &SEVERN, &State::default(), &broken).unwrap();
    assert_eq!(a.in_force[0], limit(40.0));
    // Every minute on to 2820 s (29 minutes from 1080 s): still 40; at 2880 s, open.
    broken.extend((31..=46).map(|i| at(60.0 + 60.0 * i as f64, 9.0)));
    assert_eq!(broken.last().unwrap().time_s, 2820.0);
    let a = advance(&t, &SEVERN, &State::default(), &broken).unwrap();
    assert_eq!(a.in_force[0], limit(40.0));
    broken.push(at(2880.0, 9.0));
    let a = advance(&t, &SEVERN, &State::default(), &broken).unwrap();
    assert_eq!(a.in_force[0], OPEN);
    assert_eq!(a.changes.last().unwrap().reading, broken.len() - 1);
}

#[test]
fn under_the_severn_rule_feeding_in_pieces_equals_feeding_at_once() {
    let t = table();
    // A storm rising and falling over about 3.3 hours, a reading every 45 s, for 7.5 hours.
    let readings: Vec<Reading> = (0..600)
        .map(|i| at(i as f64 * 45.0, 4.0 + 16.0 * ((i as f64) * 0.012).sin().abs()))
        .collect();
    let whole = advance(&t, &SEVERN, &State::default(), &readings).unwrap();
    assert!(whole.changes.len() >= 4, "{}", whole.changes.len());
    for size in [1, 7, 50] {
        let mut state = State::default();
        let mut got = Vec::new();
        let mut offset = 0;
        for chunk in readings.chunks(size) {
            let a = advance(&t, &SEVERN, &state, chunk).unwrap();
            got.extend(a.changes.iter().map(|c| (c.reading + offset, c.from, c.to)));
            offset += chunk.len();
            state = a.state;
        }
        assert_eq!(state, whole.state, "chunks of {size}");
        assert_eq!(got, changes(&whole), "chunks of {size}");
    }
}

#[test]
fn the_pruned_count_trigger_tightens_as_a_count_over_every_reading_does() {
    // A plain count over the whole history (no relaxing: the hold is longer than the record):
    // at each reading, the strictest step that `count` readings within the window demanded.
    let t = table();
    let rule = Hysteresis {
        hold_s: 1e9,
        relax: None,
        ..SEVERN
    };
    let gusts = [5.0, 12.0, 18.0, 22.0, 12.0, 18.0, 5.0, 22.0];
    let readings: Vec<Reading> = (0..500)
        .map(|i| at(37.0 * i as f64, gusts[(i * 7 + i / 13) % gusts.len()]))
        .collect();
    let a = advance(&t, &rule, &State::default(), &readings).unwrap();
    let steps = t.steps(0);
    let demand = |r: &Reading| SiteTable::step_of(&steps, &t.demanded(0, r.gust_ms, r.deck_angle_deg));
    let mut step = 0;
    let mut expected = Vec::new();
    for (i, r) in readings.iter().enumerate() {
        let window: Vec<usize> = readings[..=i]
            .iter()
            .filter(|q| r.time_s - q.time_s <= 600.0)
            .map(demand)
            .collect();
        if let Some(s) = (step + 1..steps.len())
            .rev()
            .find(|&s| window.iter().filter(|&&d| d >= s).count() >= 6)
        {
            expected.push((i, steps[step], steps[s]));
            step = s;
        }
    }
    assert!(expected.len() >= 2, "{expected:?}");
    assert_eq!(changes(&a), expected);
}

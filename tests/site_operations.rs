//! A bridge's postings over time (issue 14): the shipped example site replayed over a real
//! record, a synthetic storm, and the live call agreeing with the replay.
//!
//! The real record is `tests/data/tmy3-703165-sand-point-ak-wind.csv` (NREL TMY3, Sand Point,
//! Alaska; its note beside it). The test reads the raw CSV itself, finds each hour's band and
//! direction sector, and applies the hysteresis by a plain implementation of its own; only the
//! site's restriction table (the advisory's postings per band and sector) comes from the code.

use gustlimit::api::sites::{PostingsRequest, ReadingBlock, Record, Sites, postings, replay};
use gustlimit::api::{ApiError, Context};
use gustlimit::model::advisory::{LimitStatus, Posting};

const TMY3: &str = include_str!("data/tmy3-703165-sand-point-ak-wind.csv");

/// The embedded sites with their tables computed (once for the whole run).
fn site_and_ctx() -> (Sites, Context) {
    crate::common::router::ready_sites()
}

/// Strictness rank: larger is stricter (closed > lower limit > higher limit > open).
fn rank(p: &Posting) -> (u8, i64) {
    match p.status {
        LimitStatus::Open => (0, -(p.limit_kmh.unwrap_or(1e6) as i64)),
        LimitStatus::Restricted => (1, -(p.limit_kmh.unwrap() as i64)),
        LimitStatus::Closed => (2, 0),
    }
}

#[test]
fn a_year_at_sand_point_spends_the_hours_a_plain_count_gives() {
    let (sites, ctx) = site_and_ctx();
    let site = sites.get("example-bridge").unwrap();
    let f = &site.file;
    let table = site.compute(&ctx).unwrap();
    // The plain reading of the raw record: gust = mean × factor; the wind blows toward
    // from + 180°, so its angle to the deck is from + 180 − bearing; fold to [0°, 90°].
    let mut hours: Vec<(f64, f64)> = Vec::new(); // (gust, acute angle)
    for line in TMY3.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        let speed: f64 = cells[2].parse().unwrap();
        let from: f64 = cells[3].parse().unwrap();
        let mut a = (from + 180.0 - f.deck_bearing_deg) % 360.0;
        if a < 0.0 {
            a += 360.0;
        }
        if a > 180.0 {
            a -= 180.0;
        }
        let acute = if a > 90.0 { 180.0 - a } else { a };
        hours.push((speed * f.mean_to_gust_factor, acute));
    }
    assert_eq!(hours.len(), 8760);
    let band = |g: f64| f.gust_ladder_ms.iter().filter(|top| g > **top).count();
    let sector = |acute: f64| {
        let mut s = 0;
        while acute > (s + 1) as f64 * f.direction_sector_deg + 1e-9 {
            s += 1;
        }
        s
    };
    let closed = Posting {
        status: LimitStatus::Closed,
        limit: None,
        limit_kmh: None,
        safe_speed_kmh: None,
    };
    let demanded = |c: usize, g: f64, acute: f64| *table.classes[c][sector(acute)].get(band(g)).unwrap_or(&closed);
    let answer = replay(site, &Record::Csv(TMY3.to_string()), &ctx).unwrap();
    assert_eq!(answer.readings, 8760);
    let hold_h = (f.hysteresis.hold_s / 3600.0).ceil().max(1.0) as usize;
    for (c, class) in f.vehicle_classes.iter().enumerate() {
        let name = class.name.clone().unwrap();
        // The class's postings, least strict first.
        let mut steps: Vec<Posting> = table.classes[c].iter().flatten().copied().collect();
        steps.push(closed);
        steps.sort_by_key(rank);
        steps.dedup_by_key(|p| rank(p));
        let step_of = |p: &Posting| steps.iter().position(|s| rank(s) == rank(p)).unwrap();
        // Plain hysteresis, hour by hour: a strict start (closed for the first hour; the second,
        // an hour on, covers the hold and puts in force the stricter of the two hours' demands
        // with the margin); then tighten at once, and relax one step when the last `hold_h`
        // hours (each an hour apart, the hold being within them) all demanded, with the margin,
        // at most the step below.
        let mut step = steps.len() - 1;
        let mut clear_run = 0usize; // hours in a row clear of the step below
        let mut counted: Vec<(Posting, f64)> = Vec::new();
        for (i, &(g, acute)) in hours.iter().enumerate() {
            let d = step_of(&demanded(c, g, acute));
            let with_margin = |(g, acute): (f64, f64)| step_of(&demanded(c, g + f.hysteresis.margin_ms, acute));
            if i < 2 {
                // Settling: closed, then the run's strictest demand with the margin.
                if i == 1 {
                    step = with_margin(hours[0]).max(with_margin((g, acute)));
                }
            } else if d > step {
                step = d;
                clear_run = 0;
            } else if step > 0 {
                let m = step_of(&demanded(c, g + f.hysteresis.margin_ms, acute));
                if m < step {
                    clear_run += 1;
                    // The first clear hour starts the hold; `hold_h` hours later it has passed.
                    if clear_run > hold_h {
                        step -= 1;
                        clear_run = usize::from(step > 0 && m < step);
                    }
                } else {
                    clear_run = 0;
                }
            }
            let p = steps[step];
            match counted.iter_mut().find(|(q, _)| rank(q) == rank(&p)) {
                Some((_, h)) => *h += 1.0,
                None => counted.push((p, 1.0)),
            }
        }
        let service: Vec<(Posting, f64)> = answer
            .hours
            .iter()
            .filter(|h| h.class == name)
            .map(|h| (h.posting, h.hours))
            .collect();
        assert_eq!(service.len(), counted.len(), "{name}: {service:?} vs {counted:?}");
        for (p, h) in &counted {
            let got = service.iter().find(|(q, _)| rank(q) == rank(p)).map(|x| x.1);
            assert_eq!(got, Some(*h), "{name}: hours at {p:?}");
        }
        let total: f64 = service.iter().map(|x| x.1).sum();
        assert_eq!(total, 8760.0);
        // The monthly hours add up to the yearly ones.
        let monthly: f64 = answer.monthly.iter().filter(|m| m.class == name).map(|m| m.hours).sum();
        assert_eq!(monthly, 8760.0);
    }
}

fn reading(time: &str, gust_ms: f64) -> ReadingBlock {
    ReadingBlock {
        time: time.into(),
        gust_ms: Some(gust_ms),
        mean_ms: None,
        // From 330°: toward 150°, straight across a deck bearing 60°.
        direction_from_deg: 330.0,
    }
}

/// A calm feed before a storm: 8 m/s every 5 minutes from 09:35 to 09:55, which settles a new
/// state (the site's hold is 20 minutes) on 8 + 2 m/s's posting.
fn calm() -> Vec<ReadingBlock> {
    (35..60)
        .step_by(5)
        .map(|m| reading(&format!("2026-01-10T09:{m:02}:00Z"), 8.0))
        .collect()
}

/// The state [`calm`] leaves.
fn calm_state(sites: &Sites, ctx: &Context) -> String {
    let site = sites.get("example-bridge").unwrap();
    let a = postings(
        site,
        &PostingsRequest {
            state: None,
            readings: calm(),
            as_of: None,
        },
        ctx,
    )
    .unwrap();
    assert!(!a.settling);
    a.state
}

/// A storm over one hour, a reading every 5 minutes.
fn storm(gusts: &[f64]) -> Vec<ReadingBlock> {
    gusts
        .iter()
        .enumerate()
        .map(|(i, g)| {
            reading(
                &format!("2026-01-10T{:02}:{:02}:00Z", 10 + i * 5 / 60, (i * 5) % 60),
                *g,
            )
        })
        .collect()
}

#[test]
fn a_synthetic_storm_follows_the_timeline_written_out() {
    let (sites, ctx) = site_and_ctx();
    let site = sites.get("example-bridge").unwrap();
    let table = site.compute(&ctx).unwrap();
    let lorry = |g: f64| table.classes[0][2][table.band(g)];
    assert_eq!(lorry(8.0), lorry(10.0), "the calm feed settles on 8 m/s's posting");
    // After a calm feed: 10:00 8 m/s, 10:05 17 (band 20: tighten), 10:10–10:30 12 m/s (+2 = 14, band 15: clear of
    // band 20 from 10:10; the 20-minute hold passes at 10:30), 10:35 26 (band 30: tighten),
    // 10:40 5.
    let gusts = [8.0, 17.0, 12.0, 12.0, 12.0, 12.0, 12.0, 26.0, 5.0];
    let answer = postings(
        site,
        &PostingsRequest {
            state: Some(calm_state(&sites, &ctx)),
            readings: storm(&gusts),
            as_of: None,
        },
        &ctx,
    )
    .unwrap();
    let lorry_changes: Vec<(&str, Posting, Posting)> = answer
        .changes
        .iter()
        .filter(|c| c.class == "lorry")
        .map(|c| (c.time.as_str(), c.from, c.to))
        .collect();
    // A relaxation goes one step: to the class's next less strict posting anywhere in its table
    // (the module's rule), which is lorry(12) itself or stricter.
    let steps = table.steps(0);
    let one_step_down = |p: Posting| {
        let i = steps.iter().position(|s| rank(s) == rank(&p)).unwrap();
        steps[i.saturating_sub(1)]
    };
    let relaxed = if rank(&lorry(12.0)) < rank(&lorry(17.0)) {
        one_step_down(lorry(17.0))
    } else {
        lorry(17.0)
    };
    assert!(rank(&relaxed) >= rank(&lorry(12.0)));
    let mut expected = vec![];
    if lorry(17.0) != lorry(8.0) {
        expected.push(("2026-01-10T10:05:00Z", lorry(8.0), lorry(17.0)));
    }
    if relaxed != lorry(17.0) {
        expected.push(("2026-01-10T10:30:00Z", lorry(17.0), relaxed));
    }
    expected.push(("2026-01-10T10:35:00Z", relaxed, lorry(26.0)));
    assert_eq!(lorry_changes, expected);
    assert_eq!(answer.postings[0].posting, lorry(26.0));
}

#[test]
fn a_storm_that_only_rises_only_tightens_and_live_calls_equal_the_replay() {
    let (sites, ctx) = site_and_ctx();
    let site = sites.get("example-bridge").unwrap();
    let rising: Vec<f64> = (0..12).map(|i| 6.0 + 2.2 * i as f64).collect();
    let mut readings = calm();
    readings.extend(storm(&rising));
    let whole = replay(site, &Record::Readings(readings.clone()), &ctx).unwrap();
    // The calm feed settles from the strict start (at 09:55); from then the rise only tightens.
    let (settled, storm_changes) = whole
        .changes
        .split_at(whole.changes.iter().filter(|c| c.time_s < 1_768_039_200.0).count());
    assert!(
        settled
            .iter()
            .all(|c| c.from.status == LimitStatus::Closed && c.time == "2026-01-10T09:55:00Z"),
        "{settled:?}"
    );
    for c in storm_changes {
        assert!(rank(&c.to) > rank(&c.from), "a rise relaxed: {c:?}");
    }
    assert!(!storm_changes.is_empty());
    // The same readings one live call at a time, the state passed along.
    let mut state = None;
    let mut changes = Vec::new();
    for r in &readings {
        let a = postings(
            site,
            &PostingsRequest {
                state: state.take(),
                readings: vec![r.clone()],
                as_of: None,
            },
            &ctx,
        )
        .unwrap();
        changes.extend(a.changes);
        state = Some(a.state);
    }
    assert_eq!(changes, whole.changes);
}

#[test]
fn a_stale_feed_holds_and_an_old_reading_is_refused() {
    let (sites, ctx) = site_and_ctx();
    let site = sites.get("example-bridge").unwrap();
    let first = postings(
        site,
        &PostingsRequest {
            state: Some(calm_state(&sites, &ctx)),
            readings: vec![reading("2026-01-10T10:00:00Z", 27.0)],
            as_of: None,
        },
        &ctx,
    )
    .unwrap();
    let held = first.postings.clone();
    // Two hours of silence, then a calm reading: stale, so the next reading starts strict: at
    // least as strict as the posting held.
    let later = postings(
        site,
        &PostingsRequest {
            state: Some(first.state.clone()),
            readings: vec![reading("2026-01-10T12:00:00Z", 3.0)],
            as_of: None,
        },
        &ctx,
    )
    .unwrap();
    assert!(later.stale && later.settling);
    for (now, before) in later.postings.iter().zip(&held) {
        assert!(rank(&now.posting) >= rank(&before.posting), "{now:?} after {before:?}");
    }
    // A reading older than the state's last is refused naming it.
    let e = postings(
        site,
        &PostingsRequest {
            state: Some(later.state),
            readings: vec![reading("2026-01-10T11:00:00Z", 3.0)],
            as_of: None,
        },
        &ctx,
    )
    .unwrap_err();
    match e {
        ApiError::Conflict(f) => assert_eq!(f.field, "readings[0].time"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_month_without_readings_is_its_own_line_and_a_short_record_says_it_is_scaled() {
    let (sites, ctx) = site_and_ctx();
    let site = sites.get("example-bridge").unwrap();
    // The calm feed, one storm reading at 10:00, and the next reading 30 days later.
    let mut readings = calm();
    readings.push(reading("2026-01-10T10:00:00Z", 27.0));
    readings.push(reading("2026-02-09T10:00:00Z", 3.0));
    let r = replay(site, &Record::Readings(readings), &ctx).unwrap();
    // The record's spacing is 5 minutes, so the rule's staleness stays the site's 15 minutes:
    // the storm reading is evidence for 15 minutes, and the rest of the 30 days is no reading's.
    let stale_after_h = site.file.hysteresis.stale_after_s / 3600.0;
    assert_eq!(r.hours_without_readings, 30.0 * 24.0 - stale_after_h);
    for (c, class) in site.file.vehicle_classes.iter().enumerate() {
        let name = class.name.clone().unwrap_or_else(|| site.file.class_name(c));
        let at_postings: f64 = r.hours.iter().filter(|h| h.class == name).map(|h| h.hours).sum();
        assert!(
            (at_postings + r.hours_without_readings - r.record_hours).abs() < 1e-9,
            "{name}: {at_postings} + {} vs {}",
            r.hours_without_readings,
            r.record_hours
        );
        let closed: f64 = r
            .hours
            .iter()
            .filter(|h| h.class == name && h.posting.status == LimitStatus::Closed)
            .map(|h| h.hours)
            .sum();
        assert!(closed < 1.0, "{name}: {closed} h closed, not the month");
    }
    // About 30 days: every per-year figure is scaled by about 12, and the answer says so.
    let note = r.scaled_to_a_year.expect("a month's record says it is scaled");
    assert!(note.contains("× 12.1"), "{note}");
}

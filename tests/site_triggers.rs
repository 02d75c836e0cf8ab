//! A rule of time as the Severn Bridge writes it (the shipped `severn-bridge` site): a posting
//! is put in force on the 6th exceedance within 10 minutes that demands it, and lifted once no
//! gust has been above 30 knots for 30 minutes. Hand-written timelines through the live call,
//! live calls in pieces against one replay, and what the rule must never do: stay open through
//! a storm read every 10 minutes or every hour, start lenient from a lost, refused or older
//! state, count one gust sent six times as six, or let a reading from the future block the rest.

use gustlimit::api::Context;
use gustlimit::api::sites::{PostingsRequest, ReadingBlock, Record, Sites, postings_at, replay};
use gustlimit::model::advisory::Posting;

/// 30 knots in m/s.
const THIRTY_KNOTS_MS: f64 = 30.0 * 1852.0 / 3600.0;

fn sites() -> (Sites, Context) {
    crate::common::router::ready_sites()
}

/// A reading `minute` minutes after 10:00 (from −600, 00:00), a gust from the north (straight
/// across the deck, which bears east).
fn at(minute: f64, gust_ms: f64) -> ReadingBlock {
    let s = ((minute + 600.0) * 60.0).round() as i64;
    ReadingBlock {
        time: format!("2026-01-10T{:02}:{:02}:{:02}Z", s / 3600, (s / 60) % 60, s % 60),
        gust_ms: Some(gust_ms),
        mean_ms: None,
        direction_from_deg: 0.0,
    }
}

/// The state a calm feed reaches: a reading of 8 m/s every minute from 09:29 to 09:59, long
/// enough (30 minutes, the relax rule's hold) for a new state to settle from its strict start.
fn calm(sites: &Sites, ctx: &Context) -> String {
    calm_every(sites, ctx, 1)
}

/// The same, a reading every `spacing_min` minutes for 40 minutes up to `spacing_min` before
/// 10:00.
fn calm_every(sites: &Sites, ctx: &Context, spacing_min: i32) -> String {
    let calm: Vec<ReadingBlock> = (0..=40 / spacing_min)
        .rev()
        .map(|k| at(-f64::from(spacing_min * (k + 1)), 8.0))
        .collect();
    let (changes, state, now) = call(sites, ctx, None, calm);
    let table = sites.get("severn-bridge").unwrap().table().unwrap();
    assert_eq!(now, table.demanded(0, 8.0, 90.0), "settled: {changes:?}");
    state
}

/// 2026-01-10T23:00:00Z: a clock after every reading of these timelines.
const AFTER_EVERY_READING_S: f64 = 1_768_086_000.0;

/// The live call's whole answer for `readings` from `state`, with the clock at `now_s`.
fn answer(
    sites: &Sites,
    ctx: &Context,
    state: Option<String>,
    readings: Vec<ReadingBlock>,
    now_s: f64,
) -> gustlimit::api::sites::PostingsResponse {
    let site = sites.get("severn-bridge").unwrap();
    postings_at(
        site,
        &PostingsRequest {
            state,
            readings,
            as_of: None,
        },
        ctx,
        now_s,
    )
    .unwrap()
}

/// The live call for `readings` from `state`, at a clock after every reading: the lorry's
/// changes, the state, and the lorry's posting.
fn call(
    sites: &Sites,
    ctx: &Context,
    state: Option<String>,
    readings: Vec<ReadingBlock>,
) -> (Vec<(String, Posting, Posting)>, String, Posting) {
    let a = answer(sites, ctx, state, readings, AFTER_EVERY_READING_S);
    let lorry: Vec<(String, Posting, Posting)> = a
        .changes
        .iter()
        .filter(|c| c.class == "lorry")
        .map(|c| (c.time.clone(), c.from, c.to))
        .collect();
    (lorry, a.state, a.postings[0].posting)
}

#[test]
fn the_sixth_exceedance_in_ten_minutes_tightens_and_thirty_clear_minutes_lift() {
    let (sites, ctx) = sites();
    let site = sites.get("severn-bridge").unwrap();
    assert_eq!(site.file.hysteresis.tighten.unwrap().count, 6);
    let table = site.table().unwrap();
    // 18 m/s (35 knots) straight across: the posting its band demands of the lorry, and the
    // calm one.
    let (storm, calm_posting) = (table.demanded(0, 18.0, 90.0), table.demanded(0, 8.0, 90.0));
    assert_ne!(storm, calm_posting, "the model posts differently at 18 and 8 m/s");
    // 10:00 calm; 10:01 to 10:05 five gusts of 18 m/s: nothing yet.
    let mut readings = vec![at(0.0, 8.0)];
    readings.extend((1..=5).map(|m| at(m as f64, 18.0)));
    let (changes, state, now) = call(&sites, &ctx, Some(calm(&sites, &ctx)), readings);
    assert!(changes.is_empty(), "{changes:?}");
    assert_eq!(now, calm_posting);
    // 10:06, the sixth within ten minutes (10:01 to 10:06): in force at once.
    let (changes, state, now) = call(&sites, &ctx, Some(state), vec![at(6.0, 18.0)]);
    assert_eq!(changes, vec![("2026-01-10T10:06:00Z".to_string(), calm_posting, storm)]);
    assert_eq!(now, storm);
    // From 10:07 gusts of 14 m/s (at or below 30 knots) every minute: the clear run starts at
    // 10:07, and the restriction is lifted at 10:37, not at 10:36.
    let clear: Vec<ReadingBlock> = (7..=36).map(|m| at(m as f64, 14.0)).collect();
    let (changes, state, now) = call(&sites, &ctx, Some(state), clear);
    assert!(changes.is_empty(), "lifted before 30 minutes: {changes:?}");
    assert_eq!(now, storm);
    let (changes, _, now) = call(&sites, &ctx, Some(state), vec![at(37.0, 14.0)]);
    let lifted = table.demanded(0, 14.0, 90.0);
    assert_eq!(changes, vec![("2026-01-10T10:37:00Z".to_string(), storm, lifted)]);
    assert_eq!(now, lifted);
    const { assert!(14.0 < THIRTY_KNOTS_MS) };
}

#[test]
fn a_gust_above_thirty_knots_restarts_the_clear_run() {
    let (sites, ctx) = sites();
    let table = sites.get("severn-bridge").unwrap().table().unwrap();
    let storm = table.demanded(0, 18.0, 90.0);
    let mut readings: Vec<ReadingBlock> = (0..6).map(|m| at(m as f64, 18.0)).collect();
    readings.extend((6..=20).map(|m| at(m as f64, 14.0)));
    // 10:21 a gust of 16 m/s (above 30 knots, below the 40-knot band): no tightening (one
    // reading), but the run starts again at 10:22.
    readings.push(at(21.0, 16.0));
    readings.extend((22..=51).map(|m| at(m as f64, 14.0)));
    let (changes, state, now) = call(&sites, &ctx, Some(calm(&sites, &ctx)), readings);
    assert_eq!(changes.len(), 1, "{changes:?}");
    assert_eq!(now, storm, "lifted within 30 minutes of the 10:21 gust");
    let (changes, _, _) = call(&sites, &ctx, Some(state), vec![at(52.0, 14.0)]);
    assert_eq!(changes.len(), 1, "not lifted 30 minutes after the run restarted");
    assert_eq!(changes[0].0, "2026-01-10T10:52:00Z");
}

#[test]
fn live_calls_in_pieces_equal_one_replay() {
    let (sites, ctx) = sites();
    let site = sites.get("severn-bridge").unwrap();
    // Six hours of readings every minute, gusts from 4 to 26 m/s and directions all round,
    // from a fixed recurrence (no randomness).
    let readings: Vec<ReadingBlock> = (0..360)
        .map(|i| {
            let x = i as f64;
            let gust = 4.0 + 22.0 * ((x * 0.031).sin() * (x * 0.17).cos()).abs();
            let mut r = at(x, (gust * 10.0).round() / 10.0);
            r.direction_from_deg = (x * 37.0) % 360.0;
            r
        })
        .collect();
    let whole = replay(site, &Record::Readings(readings.clone()), &ctx).unwrap();
    assert!(whole.changes.len() >= 6, "{}", whole.changes.len());
    for size in [1, 7, 60] {
        let mut state = None;
        let mut changes = Vec::new();
        for chunk in readings.chunks(size) {
            let a = answer(&sites, &ctx, state.take(), chunk.to_vec(), AFTER_EVERY_READING_S);
            changes.extend(a.changes);
            state = Some(a.state);
        }
        assert_eq!(changes, whole.changes, "pieces of {size}");
    }
}

#[test]
fn a_storm_of_every_band_and_direction_keeps_the_state_within_its_bound() {
    let (sites, ctx) = sites();
    let site = sites.get("severn-bridge").unwrap();
    // Two hours of a reading every 2 s, each in another band and direction: every posting of
    // every class demanded over and over within the window.
    let gusts = [5.0, 12.0, 18.0, 22.0, 27.0, 35.0];
    let readings: Vec<ReadingBlock> = (0..3600)
        .map(|i| {
            let mut r = at(i as f64 / 30.0, gusts[i % gusts.len()]);
            r.direction_from_deg = (i as f64 * 53.0) % 360.0;
            r
        })
        .collect();
    let (_, state, _) = call(&sites, &ctx, None, readings);
    let count = site.file.hysteresis.tighten.unwrap().count as usize;
    let cells = site.file.gust_ladder_ms.len() * 2 + 1;
    let bound = gustlimit::api::sites::worst_case_chars(site.file.vehicle_classes.len(), count * cells);
    assert!(state.len() <= bound, "{} > {bound}", state.len());
    assert!(bound <= gustlimit::api::sites::STATE_MAX_CHARS);
    // And the next call takes it.
    let (_, next, _) = call(&sites, &ctx, Some(state), vec![at(121.0, 5.0)]);
    assert!(next.starts_with(gustlimit::api::sites::STATE_PREFIX));
}

#[test]
fn a_count_trigger_whose_state_could_outgrow_its_bound_is_refused() {
    let ctx = Context::default();
    let text = include_str!("../config/sites/severn-bridge.toml");
    // Ten classes, 9 sectors, 10 readings: 10 × 10 × 46 pending readings at most.
    let classes: String = (0..10)
        .map(|i| format!("\n[[vehicle_classes]]\nname = \"c{i}\"\npreset = \"xu-guo-truck\"\n"))
        .collect();
    let head = &text[..text.find("[[vehicle_classes]]").unwrap()];
    let big = head
        .replace("count = 6", "count = 10")
        .replace("direction_sector_deg = 45.0", "direction_sector_deg = 10.0")
        + &classes;
    let e = Sites::from_files([("big.toml".to_string(), big)], &ctx)
        .unwrap_err()
        .to_string();
    assert!(e.contains("hysteresis.tighten.count"), "{e}");
}

/// The lorry's posting after every reading of a replay of `readings`, by the reading's time.
fn replayed(sites: &Sites, ctx: &Context, readings: &[ReadingBlock]) -> Vec<(String, Posting)> {
    let site = sites.get("severn-bridge").unwrap();
    let r = replay(site, &Record::Readings(readings.to_vec()), ctx).unwrap();
    let mut posting = None;
    let mut changes = r.changes.iter().filter(|c| c.class == "lorry").peekable();
    readings
        .iter()
        .map(|reading| {
            while let Some(c) = changes.next_if(|c| c.time == reading.time) {
                posting = Some(c.to);
            }
            (
                reading.time.clone(),
                posting.unwrap_or(gustlimit::model::operating::CLOSED),
            )
        })
        .collect()
}

#[test]
fn a_three_hour_storm_read_every_ten_minutes_or_every_hour_tightens_at_its_first_reading() {
    let (sites, ctx) = sites();
    let table = sites.get("severn-bridge").unwrap().table().unwrap();
    // 30 m/s (58 knots) straight across; the published rule closes at 40 knots.
    let storm = table.demanded(0, 30.0, 90.0);
    assert!(storm.is_stricter_than(&table.demanded(0, 8.0, 90.0)));
    for spacing_min in [10.0, 60.0] {
        // Five calm hours (long enough to settle), then three hours of storm, then calm.
        let mut readings: Vec<ReadingBlock> = Vec::new();
        let mut minute = -300.0;
        while minute < 240.0 {
            let stormy = (0.0..180.0).contains(&minute);
            readings.push(at(minute, if stormy { 30.0 } else { 8.0 }));
            minute += spacing_min;
        }
        let postings = replayed(&sites, &ctx, &readings);
        for (reading, (time, posting)) in readings.iter().zip(&postings) {
            if reading.gust_ms == Some(30.0) {
                assert_eq!(*posting, storm, "every {spacing_min} min, at {time}");
            }
        }
        // The same storm through live calls, one reading a call, after a calm feed as sparse.
        let mut state = Some(calm_every(&sites, &ctx, 10));
        let mut minute = 0.0;
        while spacing_min == 10.0 && minute < 180.0 {
            let (_, next, now) = call(&sites, &ctx, state.take(), vec![at(minute, 30.0)]);
            assert_eq!(now, storm, "live, every 10 min, at minute {minute}");
            state = Some(next);
            minute += spacing_min;
        }
    }
}

#[test]
fn a_new_or_refused_state_in_a_storm_answers_closed_and_says_why() {
    let (sites, ctx) = sites();
    // One reading of 27 m/s with no state: the strictest posting, settling, for every class.
    let storm = vec![at(0.0, 27.0)];
    let other_key = gustlimit::api::sites::StateKey::from_secret(&"x".repeat(32)).unwrap();
    let other = Sites::embedded_keyed(&ctx, other_key).unwrap();
    other.get("severn-bridge").unwrap().compute(&ctx).unwrap();
    let (_, foreign, _) = call(&other, &ctx, None, vec![at(-1.0, 8.0)]);
    for (state, refused) in [
        (None, false),
        (Some(foreign), true),
        (Some("v2.00.00".to_string()), true),
    ] {
        let a = answer(&sites, &ctx, state, storm.clone(), AFTER_EVERY_READING_S);
        assert!(
            a.postings
                .iter()
                .all(|p| p.posting == gustlimit::model::operating::CLOSED),
            "{a:?}"
        );
        assert!(a.settling);
        assert_eq!(a.state_refused.is_some(), refused, "{:?}", a.state_refused);
    }
}

#[test]
fn an_older_token_with_the_readings_since_posts_what_they_demand() {
    let (sites, ctx) = sites();
    let table = sites.get("severn-bridge").unwrap().table().unwrap();
    let storm = table.demanded(0, 27.0, 90.0);
    // A calm state, then six storm readings a minute apart put the storm's posting in force.
    let old = calm(&sites, &ctx);
    let since: Vec<ReadingBlock> = (0..6).map(|m| at(m as f64, 27.0)).collect();
    let (_, newer, now) = call(&sites, &ctx, Some(old.clone()), since.clone());
    assert_eq!(now, storm);
    // The older token sent again with those readings and 24 calm minutes after them posts the
    // storm still: the relax rule wants 30 clear minutes, whichever token it starts from.
    let mut readings = since.clone();
    readings.extend((6..30).map(|m| at(m as f64, 8.0)));
    let (_, _, from_old) = call(&sites, &ctx, Some(old.clone()), readings.clone());
    let (_, _, from_new) = call(&sites, &ctx, Some(newer), readings[6..].to_vec());
    assert_eq!((from_old, from_new), (storm, storm));
    // A storm reading 10 minutes after the older token's last stands for those 10 minutes:
    // six exceedances, in force at once.
    let (_, _, now) = call(&sites, &ctx, Some(old), vec![at(9.0, 27.0)]);
    assert_eq!(now, storm);
}

#[test]
fn one_gust_sent_six_times_counts_once_and_a_conflict_names_both_readings() {
    let (sites, ctx) = sites();
    let site = sites.get("severn-bridge").unwrap();
    let table = site.table().unwrap();
    let calm_posting = table.demanded(0, 8.0, 90.0);
    let ask = |state: String, readings| answer(&sites, &ctx, Some(state), readings, AFTER_EVERY_READING_S);
    let a = ask(calm(&sites, &ctx), vec![at(0.0, 27.0); 6]);
    assert_eq!((a.postings[0].posting, a.duplicates), (calm_posting, 5));
    let mut other = at(0.0, 27.0);
    other.gust_ms = Some(9.0);
    let a = ask(calm(&sites, &ctx), vec![at(0.0, 27.0), other]);
    assert_eq!(a.refused.len(), 1, "{:?}", a.refused);
    assert_eq!(a.refused[0].field, "readings[1]");
    assert!(a.refused[0].message.contains("readings[0]"), "{}", a.refused[0].message);
    // In a replay the record is wrong: a 409 naming both.
    let e = replay(site, &Record::Readings(vec![at(0.0, 27.0), at(0.0, 9.0)]), &ctx).unwrap_err();
    let text = e.to_string();
    assert!(text.contains("readings[1]") && text.contains("readings[0]"), "{text}");
}

#[test]
fn a_reading_from_the_future_refuses_only_itself() {
    let (sites, ctx) = sites();
    let site = sites.get("severn-bridge").unwrap();
    let skew_s = ctx.limits.max_reading_ahead_s;
    assert!(skew_s <= 60.0, "a skew of seconds, not minutes: {skew_s}");
    // The clock at 10:10: a reading dated 290 s ahead among real ones.
    let now_s = 1_768_039_200.0 + 600.0;
    let ask = |state: String, readings| answer(&sites, &ctx, Some(state), readings, now_s);
    let ahead = at(10.0 + 290.0 / 60.0, 27.0);
    let a = ask(calm(&sites, &ctx), vec![at(9.0, 8.0), ahead]);
    assert_eq!(a.refused.len(), 1);
    assert_eq!(a.refused[0].field, "readings[1].time");
    // The real readings after it are taken: a storm from 10:10 on the clock's time.
    let a = ask(a.state, vec![at(10.0, 27.0)]);
    assert!(a.refused.is_empty(), "{:?}", a.refused);
    assert_eq!(a.postings[0].posting, site.table().unwrap().demanded(0, 27.0, 90.0));
}

#[test]
fn a_gust_of_exactly_thirty_knots_is_not_over_thirty_knots() {
    let (sites, ctx) = sites();
    let site = sites.get("severn-bridge").unwrap();
    let thirty = gustlimit::model::advisory::GustUnit::Knots.to_ms(30.0);
    assert_eq!(thirty, THIRTY_KNOTS_MS);
    // The site file writes its thresholds in knots: the ladder's top and the relax rule's are
    // 30 knots itself, not a rounded 15.4333 m/s below it.
    assert_eq!(site.file.gust_ladder_ms[1], thirty);
    assert_eq!(site.file.hysteresis.relax.unwrap().below_ms, thirty);
    let table = site.table().unwrap();
    assert_eq!(table.band(thirty), 1);
    assert_eq!(table.band(thirty.next_up()), 2);
    // A storm, then gusts of exactly 30 knots every minute: a clear run, lifted after 30 minutes.
    let storm = table.demanded(0, 27.0, 90.0);
    let mut readings: Vec<ReadingBlock> = (0..6).map(|m| at(m as f64, 27.0)).collect();
    readings.extend((6..=36).map(|m| at(m as f64, thirty)));
    let (changes, _, now) = call(&sites, &ctx, Some(calm(&sites, &ctx)), readings);
    assert_eq!(changes.first().map(|c| c.2), Some(storm));
    assert_eq!(
        changes.last().map(|c| c.0.as_str()),
        Some("2026-01-10T10:36:00Z"),
        "{changes:?}"
    );
    assert_eq!(now, table.demanded(0, thirty, 90.0));
}

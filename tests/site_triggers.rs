//! A rule of time as the Severn Bridge writes it (the shipped `severn-bridge` site): a posting
//! is put in force on the 6th reading within 10 minutes that demands it, and lifted once no gust
//! has been above 30 knots for 30 minutes. Hand-written timelines through the live call, and
//! live calls in pieces against one replay.

use gustlimit::api::Context;
use gustlimit::api::sites::{PostingsRequest, ReadingBlock, Record, Sites, postings_at, replay};
use gustlimit::model::advisory::Posting;

/// 30 knots in m/s.
const THIRTY_KNOTS_MS: f64 = 30.0 * 1852.0 / 3600.0;

fn sites() -> (Sites, Context) {
    static SITES: std::sync::OnceLock<Sites> = std::sync::OnceLock::new();
    let ctx = Context::default();
    let sites = SITES.get_or_init(|| {
        let sites = Sites::embedded(&ctx).unwrap();
        let severn = sites.get("severn-bridge").unwrap();
        severn.compute(&ctx).unwrap();
        sites
    });
    (sites.clone(), ctx)
}

/// A reading `minute` minutes after 10:00, a gust from the north (straight across the deck,
/// which bears east).
fn at(minute: f64, gust_ms: f64) -> ReadingBlock {
    let s = (minute * 60.0).round() as i64;
    ReadingBlock {
        time: format!("2026-01-10T{:02}:{:02}:{:02}Z", 10 + s / 3600, (s / 60) % 60, s % 60),
        gust_ms: Some(gust_ms),
        mean_ms: None,
        direction_from_deg: 0.0,
    }
}

/// The live call for `readings` from `state`, at a clock just after the last.
fn call(
    sites: &Sites,
    ctx: &Context,
    state: Option<String>,
    readings: Vec<ReadingBlock>,
) -> (Vec<(String, Posting, Posting)>, String, Posting) {
    let site = sites.get("severn-bridge").unwrap();
    let a = postings_at(
        site,
        &PostingsRequest {
            state,
            readings,
            as_of: None,
        },
        ctx,
        // 2026-01-10T23:00:00Z: after every reading of these timelines.
        1_768_086_000.0,
    )
    .unwrap();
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
    let (storm, calm) = (table.demanded(0, 18.0, 90.0), table.demanded(0, 8.0, 90.0));
    assert_ne!(storm, calm, "the model posts differently at 18 and 8 m/s");
    // 10:00 calm; 10:01 to 10:05 five gusts of 18 m/s: nothing yet.
    let mut readings = vec![at(0.0, 8.0)];
    readings.extend((1..=5).map(|m| at(m as f64, 18.0)));
    let (changes, state, now) = call(&sites, &ctx, None, readings);
    assert!(changes.is_empty(), "{changes:?}");
    assert_eq!(now, calm);
    // 10:06, the sixth within ten minutes (10:01 to 10:06): in force at once.
    let (changes, state, now) = call(&sites, &ctx, Some(state), vec![at(6.0, 18.0)]);
    assert_eq!(changes, vec![("2026-01-10T10:06:00Z".to_string(), calm, storm)]);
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
    let (changes, state, now) = call(&sites, &ctx, None, readings);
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
            let a = postings_at(
                site,
                &PostingsRequest {
                    state: state.take(),
                    readings: chunk.to_vec(),
                    as_of: None,
                },
                &ctx,
                1_768_086_000.0,
            )
            .unwrap();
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

//! A site's time zone: a replay counts each reading in its month in the site's zone (daylight
//! saving included), and a TMY3 record's local standard time is the zone's standard offset.

use gustlimit::api::Context;
use gustlimit::api::sites::{ReadingBlock, Record, ReplayResponse, Sites, replay};

/// The example site in `zone`, its table computed.
fn site_in(zone: &str) -> Sites {
    let ctx = Context::default();
    let example = include_str!("../config/sites/example-bridge.toml");
    let text = example.replace("time_zone = \"America/Anchorage\"", &format!("time_zone = \"{zone}\""));
    assert_ne!(text, example);
    let sites = Sites::from_files([("zoned.toml".to_string(), text)], &ctx).unwrap();
    sites.compute_all(&ctx).unwrap();
    sites
}

/// The hours a replay counts in each month, every class and posting together, for the first
/// class.
fn hours_by_month(r: &ReplayResponse) -> [f64; 12] {
    let first = &r.hours[0].class;
    let mut months = [0.0; 12];
    for m in r.monthly.iter().filter(|m| &m.class == first) {
        months[usize::from(m.month) - 1] += m.hours;
    }
    months
}

#[test]
fn readings_written_in_utc_count_in_the_site_zone_s_month() {
    let ctx = Context::default();
    // Hourly readings from 12:00 to 18:00 UTC on 31 January: in Tokyo (UTC+9) the first three
    // are 21:00 to 23:00 on 31 January and the last four 00:00 to 03:00 on 1 February.
    let readings: Vec<ReadingBlock> = (12..=18)
        .map(|h| ReadingBlock {
            time: format!("2026-01-31T{h:02}:00:00Z"),
            gust_ms: Some(5.0),
            mean_ms: None,
            direction_from_deg: 0.0,
        })
        .collect();
    let record = Record::Readings(readings);
    let tokyo = site_in("Asia/Tokyo");
    let months = hours_by_month(&replay(tokyo.get("example-bridge").unwrap(), &record, &ctx).unwrap());
    assert_eq!((months[0], months[1]), (3.0, 4.0));
    // In UTC itself all seven are January's; in Honolulu (UTC−10) too.
    for zone in ["UTC", "Pacific/Honolulu"] {
        let sites = site_in(zone);
        let months = hours_by_month(&replay(sites.get("example-bridge").unwrap(), &record, &ctx).unwrap());
        assert_eq!((months[0], months[1]), (7.0, 0.0), "{zone}");
    }
}

#[test]
fn a_tmy3_record_is_read_at_the_zone_s_standard_offset() {
    let ctx = Context::default();
    // TMY3 hours ending 23:00 and 24:00 local standard time on 30 June, and 01:00 on 1 July.
    let csv = "date_mm_dd_yyyy,hour_ending_lst,wind_speed_ms,wind_direction_deg\n\
               06/30/1991,23:00,3.0,90\n06/30/1991,24:00,3.0,90\n07/01/1991,01:00,3.0,90\n";
    let record = Record::Csv(csv.to_string());
    // Tokyo keeps no daylight saving: the hour from 23:00 on 30 June is June's, the hour from
    // 00:00 on 1 July July's; the first reading is at 22:00 JST = 13:00 UTC.
    let tokyo = site_in("Asia/Tokyo");
    let r = replay(tokyo.get("example-bridge").unwrap(), &record, &ctx).unwrap();
    // 2001-07-01T00:00:00Z is 993,945,600 s; 22:00 JST on 30 June is 11 hours before it.
    assert_eq!(r.start_time_s, 993_945_600.0 - 11.0 * 3600.0);
    let months = hours_by_month(&r);
    assert_eq!((months[5], months[6]), (2.0, 1.0));
    // London's standard time is UTC+0 and its summer time UTC+1: the record's 23:00 GMT on
    // 30 June is 00:00 BST on 1 July, so in local time two hours are July's.
    let london = site_in("Europe/London");
    let r = replay(london.get("example-bridge").unwrap(), &record, &ctx).unwrap();
    // 22:00 GMT on 30 June, two hours before 2001-07-01T00:00:00Z.
    assert_eq!(r.start_time_s, 993_945_600.0 - 2.0 * 3600.0);
    let months = hours_by_month(&r);
    assert_eq!((months[5], months[6]), (1.0, 2.0));
}

#[test]
fn an_unknown_zone_is_refused_naming_the_key() {
    let ctx = Context::default();
    let text = include_str!("../config/sites/example-bridge.toml")
        .replace("time_zone = \"America/Anchorage\"", "time_zone = \"Mars/Olympus_Mons\"");
    let e = Sites::from_files([("zoned.toml".to_string(), text)], &ctx)
        .unwrap_err()
        .to_string();
    assert!(e.contains("time_zone") && e.contains("IANA"), "{e}");
}

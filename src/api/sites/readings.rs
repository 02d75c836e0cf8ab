//! Wind readings as clients send them: a time (RFC 3339), a gust or a mean speed, and the
//! direction the wind blows from (meteorological: degrees clockwise from true north), and their
//! reduction to the model's [`Reading`] for a site.
//!
//! A record may come as CSV with the header `time,gust_ms,direction_from_deg` (or `mean_ms` for
//! a mean speed), or in the layout of NREL's TMY3 files as pvlib ships them
//! (`date_mm_dd_yyyy,hour_ending_lst,wind_speed_ms,wind_direction_deg`: hourly means, local
//! standard time). A TMY stitches months of different years into one typical year, so its year
//! is ignored: its hours are placed in one common year (2001, not a leap year) at the standard
//! offset of the site's time zone (its `time_zone`, an IANA name; UTC when it states none): the
//! zone's offset without daylight saving, as TMY3's local standard time is. Each hourly mean is
//! placed at the start of the hour it was measured over.
//!
//! The month a reading counts in (a replay's monthly hours) is its month in the site's time zone,
//! daylight saving included, whatever offset its time was written with. The zones are those of
//! the IANA database built into the binary (jiff's bundle), so a container without
//! `/usr/share/zoneinfo` reads them as any other machine does.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::SiteFile;
use crate::api::{FieldError, rules};
use crate::model::operating::{Reading, deck_angle_deg};

/// One reading as a client sends it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ReadingBlock {
    /// RFC 3339, e.g. `2026-12-15T16:40:00Z` or `2026-12-15T07:40:00-09:00`.
    #[schema(example = "2026-12-15T16:40:00Z")]
    pub time: String,
    /// The gust (m/s). Give this or `mean_ms`.
    pub gust_ms: Option<f64>,
    /// A mean speed (m/s), made a gust by the site's `mean_to_gust_factor`.
    pub mean_ms: Option<f64>,
    /// Where the wind blows from, degrees clockwise from true north.
    pub direction_from_deg: f64,
}

/// A site's time zone: the IANA zone its file names, UTC when it names none; an unknown name is
/// refused naming `time_zone`.
pub fn site_zone(site: &SiteFile) -> Result<jiff::tz::TimeZone, FieldError> {
    let Some(name) = &site.time_zone else {
        return Ok(jiff::tz::TimeZone::UTC);
    };
    jiff::tz::TimeZone::get(name).map_err(|_| {
        FieldError::new(
            "time_zone",
            format!(
                "`{}` is not a time zone of the IANA database",
                name.chars().take(64).collect::<String>()
            ),
            Some("an IANA name, e.g. Europe/London or America/Anchorage".into()),
        )
    })
}

/// The standard offset of `zone` (its offset without daylight saving) in 2001, the year a TMY3
/// record is placed in, as `±HH:MM`: the offset in force on 1 January, or on 1 July where
/// January keeps daylight saving (the southern hemisphere).
pub fn standard_offset(zone: &jiff::tz::TimeZone) -> String {
    // 2001-01-01T00:00Z and 2001-07-01T00:00Z.
    let instants = [978_307_200, 993_945_600].map(|s| jiff::Timestamp::from_second(s).expect("a 2001 instant"));
    let info = instants
        .iter()
        .map(|t| zone.to_offset_info(*t))
        .find(|i| !i.dst().is_dst())
        .unwrap_or_else(|| zone.to_offset_info(instants[0]));
    let seconds = info.offset().seconds();
    let sign = if seconds < 0 { '-' } else { '+' };
    let minutes = seconds.unsigned_abs() / 60;
    format!("{sign}{:02}:{:02}", minutes / 60, minutes % 60)
}

/// The calendar month (1–12) of the instant `time_s` (seconds since the Unix epoch) in `zone`.
pub fn month_in(zone: &jiff::tz::TimeZone, time_s: f64) -> u8 {
    jiff::Timestamp::from_second(time_s.floor() as i64)
        .map(|t| zone.to_datetime(t).month() as u8)
        .unwrap_or(1)
}

/// The offset from UTC (s) of the zone's clocks at `time_s` (seconds since the Unix epoch).
pub fn offset_in(zone: &jiff::tz::TimeZone, time_s: f64) -> f64 {
    jiff::Timestamp::from_second(time_s.floor() as i64)
        .map(|t| f64::from(zone.to_offset(t).seconds()))
        .unwrap_or(0.0)
}

/// A record reduced for one site: the readings and the month (1–12, in the site's time zone)
/// each falls in.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WindRecord {
    pub readings: Vec<Reading>,
    pub months: Vec<u8>,
    /// The time of each reading as given (for the answer).
    pub times: Vec<String>,
    /// Each reading's direction as given (degrees from north).
    pub directions_from_deg: Vec<f64>,
    /// The site's clocks' offset from UTC at each reading (s): local time is `time_s` plus it.
    pub offsets_s: Vec<f64>,
}

/// Parses an RFC 3339 time into (seconds since the Unix epoch, month 1–12 in its own offset),
/// with the `time` crate: a date that does not exist, a bad offset or any other character is
/// refused, and so is a leap second. A space for the `T` (which RFC 3339 allows by agreement)
/// is read as one.
pub fn parse_time(s: &str) -> Option<(f64, u8)> {
    use time::format_description::well_known::Rfc3339;
    let spaced;
    let s = if s.as_bytes().get(10) == Some(&b' ') {
        // Byte 10 is an ASCII space, so both sides are whole characters.
        spaced = format!("{}T{}", &s[..10], &s[11..]);
        spaced.as_str()
    } else {
        s
    };
    // A leap second (`:60`) is refused whatever its minute: one reading a second late is
    // nothing to a posting, and the schema's pattern says the same.
    if s.as_bytes().get(17..19) == Some(b"60") {
        return None;
    }
    // At most nine digits of fraction (nanoseconds), as the schema's pattern says: the `time`
    // crate would read any number of them.
    if s.as_bytes().get(19) == Some(&b'.') {
        let digits = s.as_bytes()[20..].iter().take_while(|b| b.is_ascii_digit()).count();
        if !(1..=9).contains(&digits) {
            return None;
        }
    }
    let t = time::OffsetDateTime::parse(s, &Rfc3339).ok()?;
    let seconds = t.unix_timestamp() as f64 + f64::from(t.nanosecond()) * 1e-9;
    Some((seconds, u8::from(t.month())))
}

/// How an answer names reading `i` of a request: by its index in the JSON array (`readings[3]`)
/// or by its line in the CSV file it came from (`csv line 5`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ReadingNames<'a> {
    /// The JSON array's name (`readings`).
    Json(&'a str),
    /// The CSV file's line of each reading.
    Csv(&'a [u64]),
}

impl ReadingNames<'_> {
    /// Reading `i`: `readings[i]` or `csv line N`.
    pub fn reading(&self, i: usize) -> String {
        match self {
            ReadingNames::Json(array) => format!("{array}[{i}]"),
            ReadingNames::Csv(lines) => format!("csv line {}", lines.get(i).copied().unwrap_or(0)),
        }
    }

    /// A field of reading `i`: `readings[i].time` or `csv line N: time`.
    pub fn field(&self, i: usize, name: &str) -> String {
        match self {
            ReadingNames::Json(_) => format!("{}.{name}", self.reading(i)),
            ReadingNames::Csv(_) => format!("{}: {name}", self.reading(i)),
        }
    }
}

impl WindRecord {
    /// The readings at `indices` (ascending), in that order.
    pub fn select(&self, indices: &[usize]) -> WindRecord {
        WindRecord {
            readings: indices.iter().map(|&i| self.readings[i]).collect(),
            months: indices.iter().map(|&i| self.months[i]).collect(),
            times: indices.iter().map(|&i| self.times[i].clone()).collect(),
            directions_from_deg: indices.iter().map(|&i| self.directions_from_deg[i]).collect(),
            offsets_s: indices.iter().map(|&i| self.offsets_s[i]).collect(),
        }
    }

    /// Reduces readings for `site`, refusing the first bad one by its field, named by `names`.
    pub fn from_blocks(site: &SiteFile, blocks: &[ReadingBlock], names: ReadingNames) -> Result<Self, FieldError> {
        let zone = site_zone(site)?;
        let mut record = WindRecord::default();
        for (i, b) in blocks.iter().enumerate() {
            let at = |name: &str| names.field(i, name);
            let (time_s, _) = parse_time(&b.time).ok_or_else(|| {
                FieldError::new(
                    at("time"),
                    "is not an RFC 3339 time",
                    Some("e.g. 2026-12-15T16:40:00Z".into()),
                )
            })?;
            const _: () = assert!(rules::READING_SPEED_MS.is_fixed() && rules::DIRECTION_FROM_DEG.is_fixed());
            let gust_ms = match (b.gust_ms, b.mean_ms) {
                (Some(g), None) => rules::READING_SPEED_MS.check_fixed(&at("gust_ms"), g)?,
                (None, Some(m)) => rules::READING_SPEED_MS.check_fixed(&at("mean_ms"), m)? * site.mean_to_gust_factor,
                _ => {
                    return Err(FieldError::new(
                        at("gust_ms"),
                        "give exactly one of gust_ms and mean_ms",
                        None,
                    ));
                }
            };
            let d = rules::DIRECTION_FROM_DEG.check_fixed(&at("direction_from_deg"), b.direction_from_deg)?;
            record.readings.push(Reading {
                time_s,
                gust_ms,
                deck_angle_deg: deck_angle_deg(d, site.deck_bearing_deg),
            });
            record.months.push(month_in(&zone, time_s));
            record.offsets_s.push(offset_in(&zone, time_s));
            record.times.push(b.time.clone());
            record.directions_from_deg.push(d);
        }
        Ok(record)
    }
}

/// The TMY3 layout's header.
const TMY3_HEADER: [&str; 4] = [
    "date_mm_dd_yyyy",
    "hour_ending_lst",
    "wind_speed_ms",
    "wind_direction_deg",
];

/// Which columns of a CSV record hold what (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Layout {
    /// NREL's TMY3 columns, in [`TMY3_HEADER`]'s order.
    Tmy3,
    /// `time`, `gust_ms` or `mean_ms` (`is_mean`), and `direction_from_deg`, in any order.
    Named {
        time: usize,
        speed: usize,
        is_mean: bool,
        direction: usize,
    },
}

impl Layout {
    /// The layout a header names, if any: exactly one of `gust_ms` and `mean_ms`.
    fn of(header: &[String]) -> Option<Layout> {
        if header.iter().map(String::as_str).eq(TMY3_HEADER) {
            return Some(Layout::Tmy3);
        }
        let column = |name: &str| header.iter().position(|h| h == name);
        let (speed, is_mean) = match (column("gust_ms"), column("mean_ms")) {
            (Some(gust), None) => (gust, false),
            (None, Some(mean)) => (mean, true),
            _ => return None,
        };
        Some(Layout::Named {
            time: column("time")?,
            speed,
            is_mean,
            direction: column("direction_from_deg")?,
        })
    }
}

/// Where a file's line count stands: at byte `byte`, line `line` (1-based).
struct LineCursor {
    byte: usize,
    line: u64,
}

impl LineCursor {
    /// The line of the first character at or after `byte` that ends no line (a record after
    /// blank lines starts on the first line that is not blank), counted on from where the
    /// cursor stands; `byte` is at or after it.
    fn line_at(&mut self, text: &[u8], byte: usize) -> u64 {
        let mut at = byte.min(text.len()).max(self.byte);
        while matches!(text.get(at), Some(b'\n' | b'\r')) {
            at += 1;
        }
        self.line += text[self.byte..at].iter().filter(|b| **b == b'\n').count() as u64;
        self.byte = at;
        self.line
    }
}

/// The readings of a CSV file and the line each came from.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CsvRecord {
    pub blocks: Vec<ReadingBlock>,
    /// The line of the file each reading is on (1 is the header).
    pub lines: Vec<u64>,
}

/// Parses a CSV record into reading blocks (see the module docs for the layouts), at most `max`;
/// a TMY3 record's local standard time is `standard_offset` (`±HH:MM`, [`standard_offset`]).
pub fn parse_csv(text: &str, max: usize, standard_offset: &str) -> Result<CsvRecord, FieldError> {
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| FieldError::new("csv", format!("no header: {e}"), None))?
        .iter()
        .map(str::to_string)
        .collect();
    let Some(layout) = Layout::of(&header) else {
        return Err(FieldError::new(
            "csv",
            "unknown header",
            Some(format!(
                "time,gust_ms,direction_from_deg (or mean_ms), or the TMY3 columns {}",
                TMY3_HEADER.join(",")
            )),
        ));
    };
    let mut blocks = Vec::new();
    let mut lines = Vec::new();
    let mut cursor = LineCursor { byte: 0, line: 1 };
    for (i, row) in reader.records().enumerate() {
        // The csv reader skips blank lines and does not count them: the line is the file's,
        // from the record's byte offset (which stands before the blank lines it skipped),
        // counted on from the last record's so that the file is read once.
        let position = match &row {
            Ok(r) => r.position(),
            Err(e) => e.position(),
        };
        let line = match position {
            Some(p) => cursor.line_at(text.as_bytes(), p.byte() as usize),
            None => i as u64 + 2,
        };
        let row = row.map_err(|e| FieldError::new(format!("csv line {line}"), e.to_string(), None))?;
        lines.push(line);
        if blocks.len() == max {
            return Err(FieldError::new(
                "csv",
                format!("more than {max} readings"),
                Some(format!("at most {max} (limits.max_readings_per_request)")),
            ));
        }
        let cell = |j: usize| row.get(j).unwrap_or("");
        let number = |j: usize| {
            cell(j).parse::<f64>().map_err(|_| {
                FieldError::new(
                    format!("csv line {line}"),
                    format!("`{}` is not a number", cell(j)),
                    None,
                )
            })
        };
        blocks.push(match layout {
            Layout::Tmy3 => {
                let date = cell(0);
                let hour = cell(1);
                let (m, d, h) = (
                    date.get(0..2),
                    date.get(3..5),
                    hour.get(0..2).and_then(|h| h.parse::<u32>().ok()),
                );
                let (Some(m), Some(d), Some(h)) = (m, d, h) else {
                    return Err(FieldError::new(
                        format!("csv line {line}"),
                        "not a TMY3 date and hour",
                        None,
                    ));
                };
                // An hourly mean stands for the hour it was measured over: the hour ending 01:00 is
                // placed at 00:00, so 24:00 never appears and each hour keeps its day and month.
                if !(1..=24).contains(&h) {
                    return Err(FieldError::new(
                        format!("csv line {line}"),
                        "hour_ending_lst must be 01:00 to 24:00",
                        None,
                    ));
                }
                let time = format!("2001-{m}-{d}T{:02}:00:00{standard_offset}", h - 1);
                ReadingBlock {
                    time,
                    gust_ms: None,
                    mean_ms: Some(number(2)?),
                    direction_from_deg: number(3)?,
                }
            }
            Layout::Named {
                time,
                speed,
                is_mean,
                direction,
            } => {
                let speed_ms = Some(number(speed)?);
                ReadingBlock {
                    time: cell(time).to_string(),
                    gust_ms: if is_mean { None } else { speed_ms },
                    mean_ms: if is_mean { speed_ms } else { None },
                    direction_from_deg: number(direction)?,
                }
            }
        });
    }
    Ok(CsvRecord { blocks, lines })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rfc3339_times_are_read_with_their_offset() {
        assert_eq!(parse_time("1970-01-01T00:00:00Z"), Some((0.0, 1)));
        // `date -u -d @1765816800` prints Mon Dec 15 16:40:00 UTC 2025.
        assert_eq!(parse_time("2025-12-15T16:40:00Z"), Some((1_765_816_800.0, 12)));
        assert_eq!(parse_time("2025-12-15T07:40:00-09:00"), Some((1_765_816_800.0, 12)));
        assert_eq!(parse_time("2024-02-29T00:00:00.5Z").map(|t| t.1), Some(2));
        assert_eq!(parse_time("2025-12-15 07:40:00-09:00"), Some((1_765_816_800.0, 12)));
        // Everything the schema's pattern allows: lower-case t and z, nine digits of fraction,
        // year 0000, an offset of ±23:59.
        assert_eq!(parse_time("2025-12-15t16:40:00z"), Some((1_765_816_800.0, 12)));
        assert!(parse_time("2025-12-15T16:40:00.123456789Z").is_some());
        assert!(parse_time("0000-02-29T00:00:00+23:59").is_some());
        assert!(parse_time("9999-12-31T23:59:59-23:59").is_some());
        for bad in [
            "2025-02-29T00:00:00Z",
            "2025-13-01T00:00:00Z",
            "2025-12-15 16:40",
            "2025-12-15T16:40:00+9",
            // A multi-byte character where the offset's sign should be: refused, not a panic.
            "2026-12-15T16:40:00é1:00",
            "2026-12-15T16:40:00+0é:00",
            "2026-12-15T16:40:0é",
            "2026-12-15T16:40:00.é",
            "２026-12-15T16:40:00Z",
            "1376-02-29T07:44:60z",
            "2016-12-31T23:59:60Z",
            // Ten digits of fraction, and three hundred.
            "2026-12-15T16:40:00.1234567890Z",
            &format!("2026-12-15T16:40:00.{}Z", "1".repeat(300)),
        ] {
            assert_eq!(parse_time(bad), None, "{bad}");
        }
    }

    fn block(time: &str, gust_ms: Option<f64>, mean_ms: Option<f64>, direction_from_deg: f64) -> ReadingBlock {
        ReadingBlock {
            time: time.into(),
            gust_ms,
            mean_ms,
            direction_from_deg,
        }
    }

    #[test]
    fn each_csv_layout_reads_its_columns_in_any_order() {
        let t = "2025-12-15T16:40:00Z";
        assert_eq!(
            parse_csv(
                &format!("direction_from_deg,time,gust_ms\n240,{t},21.5\n"),
                10,
                "+00:00"
            )
            .unwrap()
            .blocks,
            [block(t, Some(21.5), None, 240.0)]
        );
        assert_eq!(
            parse_csv(&format!("mean_ms,direction_from_deg,time\n14,90,{t}\n"), 10, "+00:00")
                .unwrap()
                .blocks,
            [block(t, None, Some(14.0), 90.0)]
        );
        // TMY3: the hour ending 01:00 local standard time is the hour from 00:00.
        assert_eq!(
            parse_csv(
                &format!("{}\n01/02/1988,01:00,7.2,350\n", TMY3_HEADER.join(",")),
                10,
                "-09:00"
            )
            .unwrap()
            .blocks,
            [block("2001-01-02T00:00:00-09:00", None, Some(7.2), 350.0)]
        );
    }

    #[test]
    fn a_csv_header_naming_both_or_neither_speed_or_no_time_is_refused() {
        for header in [
            "time,gust_ms,mean_ms,direction_from_deg",
            "time,direction_from_deg",
            "gust_ms,direction_from_deg",
            "time,gust_ms",
        ] {
            let e = parse_csv(&format!("{header}\n"), 10, "+00:00").unwrap_err();
            assert_eq!(
                (e.field.as_str(), e.message.as_str()),
                ("csv", "unknown header"),
                "{header}"
            );
        }
    }

    #[test]
    fn a_zone_s_standard_offset_has_no_daylight_saving() {
        let zone = |name: &str| jiff::tz::TimeZone::get(name).unwrap();
        assert_eq!(standard_offset(&zone("America/Anchorage")), "-09:00");
        assert_eq!(standard_offset(&zone("Europe/London")), "+00:00");
        assert_eq!(standard_offset(&zone("Asia/Kolkata")), "+05:30");
        // The southern hemisphere keeps daylight saving in January: July's offset is standard.
        assert_eq!(standard_offset(&zone("Australia/Sydney")), "+10:00");
        assert_eq!(standard_offset(&zone("America/St_Johns")), "-03:30");
        assert_eq!(standard_offset(&jiff::tz::TimeZone::UTC), "+00:00");
    }

    #[test]
    fn a_month_is_the_site_zone_s_with_daylight_saving() {
        let london = jiff::tz::TimeZone::get("Europe/London").unwrap();
        // 2026-06-30T23:30:00Z is 00:30 on 1 July in London's summer time (UTC+1).
        let (t, utc_month) = parse_time("2026-06-30T23:30:00Z").unwrap();
        assert_eq!((utc_month, month_in(&london, t)), (6, 7));
        // 2026-01-31T23:30:00Z is still January in London's winter (UTC+0).
        let (t, _) = parse_time("2026-01-31T23:30:00Z").unwrap();
        assert_eq!(month_in(&london, t), 1);
    }
}

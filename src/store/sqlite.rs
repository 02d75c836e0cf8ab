//! [`super::Store`] in an embedded SQLite database: one file in the data folder, WAL, every
//! commit synced before it returns (`synchronous = FULL`), so that an answer is only given for
//! what a crash or a power cut cannot take back.
//!
//! A writer starts with `BEGIN IMMEDIATE`, which takes the database's write lock at once: two
//! writers (threads or processes on one file) serialise, the second waiting up to
//! [`BUSY_TIMEOUT`]. Readers read the last commit, beside a writer (WAL).

use std::path::Path;
use std::sync::{Mutex, MutexGuard};
use std::time::Duration;

use rusqlite::{Connection, OptionalExtension, Row, params};

use super::{
    COMPUTED_KEPT_S, Computed, ComputedKind, Entry, LOG_COLUMNS, LogColumns, LogRow, NewLogColumns, STANDING,
    SiteRecord, SiteWriter, Store, StoreError, StoredReading,
};
use crate::model::advisory::Posting;
use crate::model::operating::Reading;

/// The migrations, in order: the database's `user_version` is how many have run.
const MIGRATIONS: &[&str] = &[
    include_str!("../../migrations/sqlite/0001_system_of_record.sql"),
    include_str!("../../migrations/sqlite/0002_computed.sql"),
];

/// How long a writer waits for another's lock before it fails.
pub const BUSY_TIMEOUT: Duration = Duration::from_secs(10);

/// The store in one SQLite file (module docs).
#[derive(Debug)]
pub struct SqliteStore {
    /// The connection writers use, one at a time.
    write: Mutex<Connection>,
    /// The connection reads use, beside a writer.
    read: Mutex<Connection>,
}

/// Whether SQLite's message says another connection holds the lock.
fn is_locked(message: &str) -> bool {
    message.contains("locked") || message.contains("busy")
}

fn db(e: rusqlite::Error) -> StoreError {
    StoreError::Database(e.to_string())
}

fn decode(e: serde_json::Error) -> StoreError {
    StoreError::Decode(e.to_string())
}

fn lock(m: &Mutex<Connection>) -> MutexGuard<'_, Connection> {
    // A panic inside a writer rolls its transaction back (its drop), so the connection is sound.
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn connect(path: &Path) -> Result<Connection, StoreError> {
    let conn = Connection::open(path).map_err(db)?;
    conn.busy_timeout(BUSY_TIMEOUT).map_err(db)?;
    let mode: String = conn
        .query_row("PRAGMA journal_mode = WAL", [], |r| r.get(0))
        .map_err(db)?;
    if !mode.eq_ignore_ascii_case("wal") && path != Path::new(":memory:") {
        return Err(StoreError::Database(format!(
            "{} would not take the WAL journal (it answered {mode})",
            path.display()
        )));
    }
    conn.execute_batch("PRAGMA synchronous = FULL; PRAGMA foreign_keys = ON;")
        .map_err(db)?;
    Ok(conn)
}

impl SqliteStore {
    /// Opens (or creates) the database at `path`, its folder made if missing, and runs the
    /// migrations it has not run yet.
    pub fn open(path: &Path) -> Result<Self, StoreError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| StoreError::Database(format!("{}: {e}", dir.display())))?;
        }
        // Two instances starting at once on a new file race to make it WAL and migrate it; the
        // loser is told the database is locked, at once, without the busy handler: it tries again.
        let started = std::time::Instant::now();
        loop {
            match Self::connect_both(path) {
                Err(StoreError::Database(m)) if is_locked(&m) && started.elapsed() < BUSY_TIMEOUT => {
                    std::thread::sleep(Duration::from_millis(50));
                }
                other => return other,
            }
        }
    }

    fn connect_both(path: &Path) -> Result<Self, StoreError> {
        let write = connect(path)?;
        migrate(&write)?;
        let read = connect(path)?;
        Ok(Self {
            write: Mutex::new(write),
            read: Mutex::new(read),
        })
    }
}

/// Runs the migrations past the database's `user_version`, each in its own transaction, which
/// reads the version under the write lock: an instance starting beside another runs none twice.
fn migrate(conn: &Connection) -> Result<(), StoreError> {
    loop {
        conn.execute_batch("BEGIN IMMEDIATE").map_err(db)?;
        let step = (|| {
            let done: usize = conn
                .query_row("PRAGMA user_version", [], |r| r.get::<_, i64>(0))
                .map_err(db)?
                .try_into()
                .unwrap_or(0);
            match MIGRATIONS.get(done) {
                None if done > MIGRATIONS.len() => Err(StoreError::Decode(format!(
                    "the database has run {done} migrations; this build knows {}: it was written by a newer build",
                    MIGRATIONS.len()
                ))),
                None => Ok(false),
                Some(sql) => {
                    conn.execute_batch(&format!("{sql}; PRAGMA user_version = {};", done + 1))
                        .map_err(db)?;
                    Ok(true)
                }
            }
        })();
        match step {
            Ok(more) => {
                conn.execute_batch("COMMIT").map_err(db)?;
                if !more {
                    return Ok(());
                }
            }
            Err(e) => {
                let _ = conn.execute_batch("ROLLBACK");
                return Err(e);
            }
        }
    }
}

/// A log row's columns ([`LOG_COLUMNS`]).
fn log_row(r: &Row) -> Result<LogColumns, rusqlite::Error> {
    Ok(LogColumns {
        id: r.get(0)?,
        site: r.get(1)?,
        recorded_s: r.get(2)?,
        in_force: r.get(3)?,
        kind: r.get(4)?,
        class: r.get(5)?,
        retracts: r.get(6)?,
        from: r.get(7)?,
        to: r.get(8)?,
        rule: r.get(9)?,
        table_id: r.get(10)?,
        time_s: r.get(11)?,
        time: r.get(12)?,
        gust_ms: r.get(13)?,
        deck_angle_deg: r.get(14)?,
        direction_from_deg: r.get(15)?,
    })
}

/// The rows a query of the log answers.
fn log_rows(conn: &Connection, sql: &str, params: impl rusqlite::Params) -> Result<Vec<LogRow>, StoreError> {
    let mut statement = conn.prepare_cached(sql).map_err(db)?;
    let rows = statement.query_map(params, log_row).map_err(db)?;
    rows.map(|r| r.map_err(db)?.decode()).collect()
}

fn json<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, StoreError> {
    serde_json::from_str(text).map_err(decode)
}

fn site_record(conn: &Connection, site: &str) -> Result<Option<SiteRecord>, StoreError> {
    conn.prepare_cached("SELECT record FROM sites WHERE site = ?1")
        .map_err(db)?
        .query_row([site], |r| r.get::<_, String>(0))
        .optional()
        .map_err(db)?
        .map(|text| json(&text))
        .transpose()
}

impl Store for SqliteStore {
    fn writer(&self, site: &str) -> Result<Box<dyn SiteWriter + '_>, StoreError> {
        let conn = lock(&self.write);
        conn.execute_batch("BEGIN IMMEDIATE").map_err(db)?;
        Ok(Box::new(SqliteWriter {
            conn,
            site: site.to_string(),
            done: false,
        }))
    }

    fn site(&self, site: &str) -> Result<Option<SiteRecord>, StoreError> {
        site_record(&lock(&self.read), site)
    }

    fn log(&self, site: &str, after_id: i64, limit: usize) -> Result<Vec<LogRow>, StoreError> {
        log_rows(
            &lock(&self.read),
            &format!("SELECT {LOG_COLUMNS} FROM log WHERE site = ?1 AND id > ?2 ORDER BY id LIMIT ?3"),
            params![site, after_id, limit as i64],
        )
    }

    fn changes(&self, site: &str, since_s: f64, limit: usize) -> Result<Vec<LogRow>, StoreError> {
        log_rows(
            &lock(&self.read),
            &format!(
                "SELECT {LOG_COLUMNS} FROM log WHERE site = ?1 AND time_s >= ?2 AND {STANDING} \
                 ORDER BY time_s, class, id LIMIT ?3"
            ),
            params![site, since_s, limit as i64],
        )
    }

    fn latest_changes(&self, site: &str, since_s: f64, limit: usize) -> Result<Vec<LogRow>, StoreError> {
        let mut rows = log_rows(
            &lock(&self.read),
            &format!(
                "SELECT {LOG_COLUMNS} FROM log WHERE site = ?1 AND time_s >= ?2 AND {STANDING} \
                 ORDER BY time_s DESC, class DESC, id DESC LIMIT ?3"
            ),
            params![site, since_s, limit as i64],
        )?;
        rows.reverse();
        Ok(rows)
    }

    fn last_changes(&self, site: &str, classes: usize) -> Result<Vec<LogRow>, StoreError> {
        let conn = lock(&self.read);
        let mut rows = Vec::new();
        for class in 0..classes as i64 {
            rows.extend(log_rows(
                &conn,
                &format!(
                    "SELECT {LOG_COLUMNS} FROM log WHERE site = ?1 AND class = ?2 AND {STANDING} \
                     ORDER BY id DESC LIMIT 1"
                ),
                params![site, class],
            )?);
        }
        Ok(rows)
    }

    fn computed(&self, identity: &str, kind: ComputedKind) -> Result<Option<String>, StoreError> {
        lock(&self.read)
            .query_row(
                "SELECT value FROM computed WHERE identity = ?1 AND kind = ?2",
                params![identity, kind.name()],
                |r| r.get(0),
            )
            .optional()
            .map_err(db)
    }

    fn keep_computed(&self, c: &Computed) -> Result<(), StoreError> {
        let conn = lock(&self.write);
        conn.execute(
            "INSERT INTO computed (identity, kind, site, value, recorded_s) VALUES (?1, ?2, ?3, ?4, ?5) \
             ON CONFLICT (identity, kind) DO NOTHING",
            params![c.identity, c.kind.name(), c.site, c.value, c.recorded_s],
        )
        .map_err(db)?;
        conn.execute(
            "DELETE FROM computed WHERE site = ?1 AND identity <> ?2 AND recorded_s < ?3",
            params![c.site, c.identity, c.recorded_s - COMPUTED_KEPT_S],
        )
        .map(drop)
        .map_err(db)
    }
}

/// A write in progress: the write connection, inside `BEGIN IMMEDIATE`.
struct SqliteWriter<'a> {
    conn: MutexGuard<'a, Connection>,
    site: String,
    done: bool,
}

impl Drop for SqliteWriter<'_> {
    fn drop(&mut self) {
        if !self.done {
            // Nothing of an uncommitted write survives it.
            let _ = self.conn.execute_batch("ROLLBACK");
        }
    }
}

impl SiteWriter for SqliteWriter<'_> {
    fn record(&mut self) -> Result<Option<SiteRecord>, StoreError> {
        site_record(&self.conn, &self.site)
    }

    fn reading_at(&mut self, time_s: f64) -> Result<Option<StoredReading>, StoreError> {
        self.conn
            .prepare_cached(
                "SELECT time_s, gust_ms, deck_angle_deg, time, direction_from_deg FROM readings \
                 WHERE site = ?1 AND time_s = ?2",
            )
            .map_err(db)?
            .query_row(params![self.site, time_s], stored_reading)
            .optional()
            .map_err(db)
    }

    fn readings_after(&mut self, after_s: Option<f64>) -> Result<Vec<StoredReading>, StoreError> {
        let mut statement = self
            .conn
            .prepare_cached(
                "SELECT time_s, gust_ms, deck_angle_deg, time, direction_from_deg FROM readings \
                 WHERE site = ?1 AND time_s > ?2 ORDER BY time_s",
            )
            .map_err(db)?;
        let rows = statement
            .query_map(params![self.site, after_s.unwrap_or(f64::NEG_INFINITY)], stored_reading)
            .map_err(db)?;
        rows.map(|r| r.map_err(db)).collect()
    }

    fn insert_reading(&mut self, r: &StoredReading) -> Result<(), StoreError> {
        self.conn
            .prepare_cached(
                "INSERT INTO readings (site, time_s, gust_ms, deck_angle_deg, direction_from_deg, time) \
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
            )
            .map_err(db)?
            .execute(params![
                self.site,
                r.reading.time_s,
                r.reading.gust_ms,
                r.reading.deck_angle_deg,
                r.direction_from_deg,
                r.time
            ])
            .map_err(db)
            .map(drop)
    }

    fn open_changes(&mut self, after_s: Option<f64>) -> Result<Vec<LogRow>, StoreError> {
        log_rows(
            &self.conn,
            &format!("SELECT {LOG_COLUMNS} FROM log WHERE site = ?1 AND time_s > ?2 AND {STANDING} ORDER BY id"),
            params![self.site, after_s.unwrap_or(f64::NEG_INFINITY)],
        )
    }

    fn append(&mut self, entry: &Entry, in_force: &[Posting], recorded_s: f64) -> Result<i64, StoreError> {
        let in_force = serde_json::to_string(in_force).map_err(decode)?;
        let c = NewLogColumns::of(entry)?;
        self.conn
            .prepare_cached(
                "INSERT INTO log (site, recorded_s, in_force, kind, class, retracts, from_posting, to_posting, rule, \
                 table_id, time_s, time, gust_ms, deck_angle_deg, direction_from_deg) \
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15)",
            )
            .map_err(db)?
            .execute(params![
                self.site,
                recorded_s,
                in_force,
                c.kind,
                c.class,
                c.retracts,
                c.from,
                c.to,
                c.rule,
                c.table_id,
                c.time_s,
                c.time,
                c.gust_ms,
                c.deck_angle_deg,
                c.direction_from_deg
            ])
            .map_err(db)?;
        Ok(self.conn.last_insert_rowid())
    }

    fn set_record(&mut self, record: &SiteRecord) -> Result<(), StoreError> {
        let text = serde_json::to_string(record).map_err(decode)?;
        self.conn
            .prepare_cached(
                "INSERT INTO sites (site, record) VALUES (?1, ?2) ON CONFLICT (site) DO UPDATE SET record = excluded.record",
            )
            .map_err(db)?
            .execute(params![self.site, text])
            .map_err(db)
            .map(drop)
    }

    fn commit(mut self: Box<Self>) -> Result<(), StoreError> {
        self.conn.execute_batch("COMMIT").map_err(db)?;
        self.done = true;
        Ok(())
    }
}

fn stored_reading(r: &Row) -> Result<StoredReading, rusqlite::Error> {
    Ok(StoredReading {
        reading: Reading {
            time_s: r.get(0)?,
            gust_ms: r.get(1)?,
            deck_angle_deg: r.get(2)?,
        },
        time: r.get(3)?,
        direction_from_deg: r.get(4)?,
    })
}

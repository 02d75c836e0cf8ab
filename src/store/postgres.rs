//! [`super::Store`] in PostgreSQL, for replicas that share sites: the same tables as SQLite's
//! (migrations/postgres), every write committed before it returns.
//!
//! A writer takes a transaction-scoped advisory lock on its site (`pg_advisory_xact_lock` of the
//! site name's 64-bit hash) before it reads anything: two replicas taking readings of one site
//! serialise, whole batch against whole batch, and the lock goes with the commit or the
//! rollback (or the connection, when a replica dies). Because a site's log rows are written
//! only under its lock, their ids ascend in the order they were committed, which the live
//! stream's `Last-Event-ID` relies on (per site; rows of two sites may commit out of id order).
//!
//! The `postgres` crate is the blocking client: every call here runs on the pool's threads,
//! never on the async workers.

use std::sync::{Mutex, MutexGuard};

use postgres::{Client, NoTls, Row};

use super::{
    COMPUTED_KEPT_S, Computed, ComputedKind, Entry, LOG_COLUMNS, LogColumns, LogRow, NewLogColumns, STANDING,
    SiteRecord, SiteWriter, Store, StoreError, StoredReading,
};
use crate::model::advisory::Posting;
use crate::model::operating::Reading;

/// The migrations, in order; `schema_migrations` records those run.
const MIGRATIONS: &[&str] = &[
    include_str!("../../migrations/postgres/0001_system_of_record.sql"),
    include_str!("../../migrations/postgres/0002_computed.sql"),
];

/// The advisory lock migrations run under (any fixed number; a site's lock is its name's hash).
const MIGRATION_LOCK: i64 = 0x6775_7374_6c69_6d74; // "gustlimt"

/// The store in a PostgreSQL database (module docs).
pub struct PostgresStore {
    write: Mutex<Client>,
    read: Mutex<Client>,
}

/// Names the store, never its URL (which may hold a password).
impl std::fmt::Debug for PostgresStore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("PostgresStore")
    }
}

fn db(e: postgres::Error) -> StoreError {
    StoreError::Database(e.to_string())
}

fn lock(m: &Mutex<Client>) -> MutexGuard<'_, Client> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

impl PostgresStore {
    /// Connects (twice: a writer and a reader) to `url` (`postgres://user@host:port/db`) and runs
    /// the migrations not yet run, under an advisory lock so that replicas starting together run
    /// each once.
    pub fn connect(url: &str) -> Result<Self, StoreError> {
        let mut write = Client::connect(url, NoTls).map_err(db)?;
        migrate(&mut write)?;
        let read = Client::connect(url, NoTls).map_err(db)?;
        Ok(Self {
            write: Mutex::new(write),
            read: Mutex::new(read),
        })
    }
}

fn migrate(client: &mut Client) -> Result<(), StoreError> {
    let mut t = client.transaction().map_err(db)?;
    t.execute("SELECT pg_advisory_xact_lock($1)", &[&MIGRATION_LOCK])
        .map_err(db)?;
    t.batch_execute("CREATE TABLE IF NOT EXISTS schema_migrations (version INTEGER PRIMARY KEY)")
        .map_err(db)?;
    let done: i64 = t
        .query_one("SELECT count(*) FROM schema_migrations", &[])
        .map_err(db)?
        .get(0);
    let done = usize::try_from(done).unwrap_or(0);
    if done > MIGRATIONS.len() {
        return Err(StoreError::Decode(format!(
            "the database has run {done} migrations; this build knows {}: it was written by a newer build",
            MIGRATIONS.len()
        )));
    }
    for (i, sql) in MIGRATIONS.iter().enumerate().skip(done) {
        t.batch_execute(sql).map_err(db)?;
        t.execute(
            "INSERT INTO schema_migrations (version) VALUES ($1)",
            &[&(i as i32 + 1)],
        )
        .map_err(db)?;
    }
    t.commit().map_err(db)
}

fn log_columns(r: &Row) -> Result<LogColumns, StoreError> {
    Ok(LogColumns {
        id: r.try_get(0).map_err(db)?,
        site: r.try_get(1).map_err(db)?,
        recorded_s: r.try_get(2).map_err(db)?,
        in_force: r.try_get(3).map_err(db)?,
        kind: r.try_get(4).map_err(db)?,
        class: r.try_get(5).map_err(db)?,
        retracts: r.try_get(6).map_err(db)?,
        from: r.try_get(7).map_err(db)?,
        to: r.try_get(8).map_err(db)?,
        rule: r.try_get(9).map_err(db)?,
        table_id: r.try_get(10).map_err(db)?,
        time_s: r.try_get(11).map_err(db)?,
        time: r.try_get(12).map_err(db)?,
        gust_ms: r.try_get(13).map_err(db)?,
        deck_angle_deg: r.try_get(14).map_err(db)?,
        direction_from_deg: r.try_get(15).map_err(db)?,
    })
}

fn log_rows(
    client: &mut Client,
    sql: &str,
    params: &[&(dyn postgres::types::ToSql + Sync)],
) -> Result<Vec<LogRow>, StoreError> {
    client
        .query(sql, params)
        .map_err(db)?
        .iter()
        .map(|r| log_columns(r)?.decode())
        .collect()
}

fn site_record(client: &mut Client, site: &str) -> Result<Option<SiteRecord>, StoreError> {
    client
        .query_opt("SELECT record FROM sites WHERE site = $1", &[&site])
        .map_err(db)?
        .map(|r| serde_json::from_str(r.get::<_, &str>(0)).map_err(|e| StoreError::Decode(e.to_string())))
        .transpose()
}

fn stored_reading(r: &Row) -> StoredReading {
    StoredReading {
        reading: Reading {
            time_s: r.get(0),
            gust_ms: r.get(1),
            deck_angle_deg: r.get(2),
        },
        time: r.get(3),
        direction_from_deg: r.get(4),
    }
}

impl Store for PostgresStore {
    fn writer(&self, site: &str) -> Result<Box<dyn SiteWriter + '_>, StoreError> {
        let mut client = lock(&self.write);
        client.batch_execute("BEGIN").map_err(db)?;
        let mut writer = PostgresWriter {
            client,
            site: site.to_string(),
            done: false,
        };
        writer
            .client
            .execute("SELECT pg_advisory_xact_lock(hashtextextended($1, 0))", &[&site])
            .map_err(db)?;
        Ok(Box::new(writer))
    }

    fn site(&self, site: &str) -> Result<Option<SiteRecord>, StoreError> {
        site_record(&mut lock(&self.read), site)
    }

    fn log(&self, site: &str, after_id: i64, limit: usize) -> Result<Vec<LogRow>, StoreError> {
        log_rows(
            &mut lock(&self.read),
            &format!("SELECT {LOG_COLUMNS} FROM log WHERE site = $1 AND id > $2 ORDER BY id LIMIT $3"),
            &[&site, &after_id, &(limit as i64)],
        )
    }

    fn changes(&self, site: &str, since_s: f64, limit: usize) -> Result<Vec<LogRow>, StoreError> {
        log_rows(
            &mut lock(&self.read),
            &format!(
                "SELECT {LOG_COLUMNS} FROM log WHERE site = $1 AND time_s >= $2 AND {STANDING} \
                 ORDER BY time_s, class, id LIMIT $3"
            ),
            &[&site, &since_s, &(limit as i64)],
        )
    }

    fn latest_changes(&self, site: &str, since_s: f64, limit: usize) -> Result<Vec<LogRow>, StoreError> {
        let mut rows = log_rows(
            &mut lock(&self.read),
            &format!(
                "SELECT {LOG_COLUMNS} FROM log WHERE site = $1 AND time_s >= $2 AND {STANDING} \
                 ORDER BY time_s DESC, class DESC, id DESC LIMIT $3"
            ),
            &[&site, &since_s, &(limit as i64)],
        )?;
        rows.reverse();
        Ok(rows)
    }

    fn last_changes(&self, site: &str, classes: usize) -> Result<Vec<LogRow>, StoreError> {
        let mut client = lock(&self.read);
        let mut rows = Vec::new();
        for class in 0..classes as i64 {
            rows.extend(log_rows(
                &mut client,
                &format!(
                    "SELECT {LOG_COLUMNS} FROM log WHERE site = $1 AND class = $2 AND {STANDING} \
                     ORDER BY id DESC LIMIT 1"
                ),
                &[&site, &class],
            )?);
        }
        Ok(rows)
    }

    fn computed(&self, identity: &str, kind: ComputedKind) -> Result<Option<String>, StoreError> {
        lock(&self.read)
            .query_opt(
                "SELECT value FROM computed WHERE identity = $1 AND kind = $2",
                &[&identity, &kind.name()],
            )
            .map(|row| row.map(|r| r.get(0)))
            .map_err(db)
    }

    fn keep_computed(&self, c: &Computed) -> Result<(), StoreError> {
        let mut client = lock(&self.write);
        client
            .execute(
                "INSERT INTO computed (identity, kind, site, value, recorded_s) VALUES ($1, $2, $3, $4, $5) \
                 ON CONFLICT (identity, kind) DO NOTHING",
                &[&c.identity, &c.kind.name(), &c.site, &c.value, &c.recorded_s],
            )
            .map_err(db)?;
        client
            .execute(
                "DELETE FROM computed WHERE site = $1 AND identity <> $2 AND recorded_s < $3",
                &[&c.site, &c.identity, &(c.recorded_s - COMPUTED_KEPT_S)],
            )
            .map(drop)
            .map_err(db)
    }
}

/// A write in progress: the write connection inside a transaction holding the site's lock.
struct PostgresWriter<'a> {
    client: MutexGuard<'a, Client>,
    site: String,
    done: bool,
}

impl Drop for PostgresWriter<'_> {
    fn drop(&mut self) {
        if !self.done {
            let _ = self.client.batch_execute("ROLLBACK");
        }
    }
}

impl SiteWriter for PostgresWriter<'_> {
    fn record(&mut self) -> Result<Option<SiteRecord>, StoreError> {
        site_record(&mut self.client, &self.site)
    }

    fn reading_at(&mut self, time_s: f64) -> Result<Option<StoredReading>, StoreError> {
        Ok(self
            .client
            .query_opt(
                "SELECT time_s, gust_ms, deck_angle_deg, time, direction_from_deg FROM readings \
                 WHERE site = $1 AND time_s = $2",
                &[&self.site, &time_s],
            )
            .map_err(db)?
            .as_ref()
            .map(stored_reading))
    }

    fn readings_after(&mut self, after_s: Option<f64>) -> Result<Vec<StoredReading>, StoreError> {
        Ok(self
            .client
            .query(
                "SELECT time_s, gust_ms, deck_angle_deg, time, direction_from_deg FROM readings \
                 WHERE site = $1 AND time_s > $2 ORDER BY time_s",
                &[&self.site, &after_s.unwrap_or(f64::NEG_INFINITY)],
            )
            .map_err(db)?
            .iter()
            .map(stored_reading)
            .collect())
    }

    fn insert_reading(&mut self, r: &StoredReading) -> Result<(), StoreError> {
        self.client
            .execute(
                "INSERT INTO readings (site, time_s, gust_ms, deck_angle_deg, direction_from_deg, time) \
                 VALUES ($1, $2, $3, $4, $5, $6)",
                &[
                    &self.site,
                    &r.reading.time_s,
                    &r.reading.gust_ms,
                    &r.reading.deck_angle_deg,
                    &r.direction_from_deg,
                    &r.time,
                ],
            )
            .map_err(db)
            .map(drop)
    }

    fn open_changes(&mut self, after_s: Option<f64>) -> Result<Vec<LogRow>, StoreError> {
        log_rows(
            &mut self.client,
            &format!("SELECT {LOG_COLUMNS} FROM log WHERE site = $1 AND time_s > $2 AND {STANDING} ORDER BY id"),
            &[&self.site, &after_s.unwrap_or(f64::NEG_INFINITY)],
        )
    }

    fn append(&mut self, entry: &Entry, in_force: &[Posting], recorded_s: f64) -> Result<i64, StoreError> {
        let in_force = serde_json::to_string(in_force).map_err(|e| StoreError::Decode(e.to_string()))?;
        let c = NewLogColumns::of(entry)?;
        let row = self
            .client
            .query_one(
                "INSERT INTO log (site, recorded_s, in_force, kind, class, retracts, from_posting, to_posting, rule, \
                 table_id, time_s, time, gust_ms, deck_angle_deg, direction_from_deg) \
                 VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, $14, $15) RETURNING id",
                &[
                    &self.site,
                    &recorded_s,
                    &in_force,
                    &c.kind,
                    &c.class,
                    &c.retracts,
                    &c.from,
                    &c.to,
                    &c.rule,
                    &c.table_id,
                    &c.time_s,
                    &c.time,
                    &c.gust_ms,
                    &c.deck_angle_deg,
                    &c.direction_from_deg,
                ],
            )
            .map_err(db)?;
        Ok(row.get(0))
    }

    fn set_record(&mut self, record: &SiteRecord) -> Result<(), StoreError> {
        let text = serde_json::to_string(record).map_err(|e| StoreError::Decode(e.to_string()))?;
        self.client
            .execute(
                "INSERT INTO sites (site, record) VALUES ($1, $2) \
                 ON CONFLICT (site) DO UPDATE SET record = excluded.record",
                &[&self.site, &text],
            )
            .map_err(db)
            .map(drop)
    }

    fn commit(mut self: Box<Self>) -> Result<(), StoreError> {
        self.client.batch_execute("COMMIT").map_err(db)?;
        self.done = true;
        Ok(())
    }
}

-- The system of record (src/store): what is kept of each site, its readings and its log.

-- What is kept of a site beside its readings and its log: a JSON `SiteRecord`
-- (the table's identity, the rule's checkpoint and its state after every reading).
CREATE TABLE sites (
    site   TEXT PRIMARY KEY,
    record TEXT NOT NULL
) WITHOUT ROWID;

-- One reading per instant of a site: a retry of the same reading adds nothing.
CREATE TABLE readings (
    site               TEXT NOT NULL,
    time_s             REAL NOT NULL,
    gust_ms            REAL NOT NULL,
    deck_angle_deg     REAL NOT NULL,
    direction_from_deg REAL NOT NULL,
    time               TEXT NOT NULL,
    PRIMARY KEY (site, time_s)
) WITHOUT ROWID;

-- The log, append-only: a change of posting, or the retraction of one a late reading undid.
CREATE TABLE log (
    id                 INTEGER PRIMARY KEY AUTOINCREMENT,
    site               TEXT NOT NULL,
    recorded_s         REAL NOT NULL,
    in_force           TEXT NOT NULL,
    kind               TEXT NOT NULL CHECK (kind IN ('change', 'retraction')),
    class              INTEGER NOT NULL,
    retracts           INTEGER REFERENCES log (id),
    from_posting       TEXT,
    to_posting         TEXT,
    rule               TEXT,
    table_id           TEXT,
    time_s             REAL,
    time               TEXT,
    gust_ms            REAL,
    deck_angle_deg     REAL,
    direction_from_deg REAL,
    CHECK ((kind = 'retraction') = (retracts IS NOT NULL))
);
CREATE INDEX log_by_site ON log (site, id);
CREATE INDEX log_by_reading ON log (site, time_s);
CREATE INDEX log_by_class ON log (site, class, id);
CREATE UNIQUE INDEX log_retracted ON log (retracts) WHERE retracts IS NOT NULL;

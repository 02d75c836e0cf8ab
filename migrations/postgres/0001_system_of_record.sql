-- The system of record (src/store) in PostgreSQL: the tables of migrations/sqlite/0001.

-- What is kept of a site beside its readings and its log: a JSON `SiteRecord`.
CREATE TABLE sites (
    site   TEXT PRIMARY KEY,
    record TEXT NOT NULL
);

-- One reading per instant of a site: a retry of the same reading adds nothing.
CREATE TABLE readings (
    site               TEXT NOT NULL,
    time_s             DOUBLE PRECISION NOT NULL,
    gust_ms            DOUBLE PRECISION NOT NULL,
    deck_angle_deg     DOUBLE PRECISION NOT NULL,
    direction_from_deg DOUBLE PRECISION NOT NULL,
    time               TEXT NOT NULL,
    PRIMARY KEY (site, time_s)
);

-- The log, append-only: a change of posting, or the retraction of one a late reading undid.
CREATE TABLE log (
    id                 BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
    site               TEXT NOT NULL,
    recorded_s         DOUBLE PRECISION NOT NULL,
    in_force           TEXT NOT NULL,
    kind               TEXT NOT NULL CHECK (kind IN ('change', 'retraction')),
    class              BIGINT NOT NULL,
    retracts           BIGINT REFERENCES log (id),
    from_posting       TEXT,
    to_posting         TEXT,
    rule               TEXT,
    table_id           TEXT,
    time_s             DOUBLE PRECISION,
    time               TEXT,
    gust_ms            DOUBLE PRECISION,
    deck_angle_deg     DOUBLE PRECISION,
    direction_from_deg DOUBLE PRECISION,
    CHECK ((kind = 'retraction') = (retracts IS NOT NULL))
);
CREATE INDEX log_by_site ON log (site, id);
CREATE INDEX log_by_reading ON log (site, time_s);
CREATE INDEX log_by_class ON log (site, class, id);
CREATE UNIQUE INDEX log_retracted ON log (retracts) WHERE retracts IS NOT NULL;

-- What a site's file computes (its table, exposure and policy audit), kept under the identity of
-- what it was computed from (the file, the advisory's plan, the method and the build), so that a
-- restart or another replica loads it instead of computing it again (src/store, `Computed`).
CREATE TABLE computed (
    identity   TEXT NOT NULL,
    kind       TEXT NOT NULL CHECK (kind IN ('table', 'exposure', 'audit')),
    site       TEXT NOT NULL,
    value      TEXT NOT NULL,
    recorded_s REAL NOT NULL,
    PRIMARY KEY (identity, kind)
) WITHOUT ROWID;

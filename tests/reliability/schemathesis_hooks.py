"""Schemathesis hooks for gustlimit (loaded through SCHEMATHESIS_HOOKS by schemathesis.sh).

`positive_data_acceptance` is configured (schemathesis.toml) to accept 2xx and 422, and this
check narrows the 422: a schema-valid body may be refused only with the one documented refusal,
the cost budget (`urn:gustlimit:problem:over-budget`). Any other 422 to a body the schema
allows means the schema promises what the service does not do.
"""

import json

import schemathesis

BUDGET = "urn:gustlimit:problem:over-budget"


@schemathesis.check
def schema_valid_refused_only_by_the_budget(ctx, response, case):
    meta = case.meta
    if meta is None or not meta.generation.mode.is_positive or response.status_code != 422:
        return None
    try:
        kind = json.loads(response.content).get("type")
    except (ValueError, AttributeError):
        kind = None
    if kind != BUDGET:
        raise AssertionError(
            f"a schema-valid body was refused with {kind!r}; only {BUDGET} may refuse one"
            f"\n{response.content[:600]!r}"
        )
    return None

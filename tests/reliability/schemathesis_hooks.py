"""Schemathesis hooks for gustlimit (loaded through SCHEMATHESIS_HOOKS by schemathesis.sh).

`positive_data_acceptance` is configured (schemathesis.toml) to accept 2xx, 409 and 422, and
this check narrows them: a schema-valid body may be refused only with the documented refusals,
the cost budget (422 `urn:gustlimit:problem:over-budget`), a live reading dated ahead of the
service's clock (422 `urn:gustlimit:problem:time-ahead`: a schema cannot say what time it is)
and, on a site's routes, a conflict with the state, the order of the readings or the site's
classes (409 `urn:gustlimit:problem:state-conflict`: a schema cannot say that times ascend, that
a token was issued by this service or how many classes a site has), the audit of a site that states no policy (404
`urn:gustlimit:problem:no-such-policy`, reached by the stateful phase with a name from
`GET /sites`), and a climate whose sectors do not cut the circle into equal pieces (422
`urn:gustlimit:problem:invalid-field` naming `sectors[i].direction_from_deg`: a schema cannot say
that the centres of a list are equally spaced). Any other refusal of a body the schema allows
means the schema promises what the service does not do.
"""

import json
import re

import schemathesis

BUDGET = "urn:gustlimit:problem:over-budget"
AHEAD = "urn:gustlimit:problem:time-ahead"
CONFLICT = "urn:gustlimit:problem:state-conflict"
NO_POLICY = "urn:gustlimit:problem:no-such-policy"
INVALID = "urn:gustlimit:problem:invalid-field"
ALLOWED = {422: {BUDGET, AHEAD}, 409: {CONFLICT}, 404: {NO_POLICY}}
# The one field refusal a schema cannot prevent: climate sectors that are not a partition.
PARTITION_FIELD = re.compile(r"^sectors\[\d+\]\.direction_from_deg$")


@schemathesis.check
def schema_valid_refused_only_as_documented(ctx, response, case):
    meta = case.meta
    if meta is None or not meta.generation.mode.is_positive or response.status_code not in ALLOWED:
        return None
    allowed = ALLOWED[response.status_code]
    try:
        problem = json.loads(response.content)
        kind, field = problem.get("type"), problem.get("field") or ""
    except (ValueError, AttributeError):
        kind, field = None, ""
    partition = (
        response.status_code == 422
        and kind == INVALID
        and case.operation.path.endswith("/climate")
        and PARTITION_FIELD.match(field)
    )
    if kind not in allowed and not partition:
        raise AssertionError(
            f"a schema-valid body was refused with {kind!r}; only {sorted(allowed)} may refuse one with {response.status_code}"
            f"\n{response.content[:600]!r}"
        )
    return None

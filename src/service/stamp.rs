//! The request rules ([`crate::api::rules`]) written into the OpenAPI document: each field's
//! bounds and default from the running limits, the fleet's class names, and the rules that
//! span fields (`cross_field`).

use serde_json::{Map, Value, json};

use crate::api::limits::Limits;
use crate::api::rules::*;

/// The schema object of `(schema, property)` in an OpenAPI document (`property` empty: the
/// schema itself).
fn target<'a>(doc: &'a mut Value, schema: &str, property: &str) -> Option<&'a mut Map<String, Value>> {
    let s = doc.pointer_mut(&format!("/components/schemas/{schema}"))?;
    let s = if property.is_empty() {
        s
    } else {
        s.get_mut("properties")?.get_mut(property)?
    };
    s.as_object_mut()
}

/// Writes every rule's bounds, and every field's default, into `doc` (an OpenAPI document as
/// JSON) for `limits`, and the fleet's class names (`presets`) as the values a preset may take.
/// Returns the places that were not found (none, for this crate's document).
pub fn stamp(doc: &mut Value, limits: &Limits, presets: &[&str]) -> Vec<String> {
    let mut missing = Vec::new();
    let mut names: Vec<Value> = presets.iter().map(|p| json!(p)).collect();
    names.push(Value::Null);
    // A traffic profile: an hour's crossings as `traffic[].per_hour`'s rule.
    let per_hour = crate::api::rules::TRAFFIC_PER_HOUR;
    let hours = crate::api::sites::PROFILE_HOURS;
    let profile = json!({
        "minItems": hours,
        "maxItems": hours,
        "items": {"type": "number", "minimum": per_hour.min, "maximum": per_hour.max.value(limits)},
    });
    // Keywords of string and list fields that no numeric rule states.
    let keywords = [
        ("VehicleBlock", "preset", json!({"enum": names})),
        ("VehicleClassBlock", "preset", json!({"enum": names})),
        ("ReadingBlock", "time", json!({"pattern": READING_TIME_PATTERN})),
        ("PostingsRequest", "as_of", json!({"pattern": READING_TIME_PATTERN})),
        // Any string up to the longest token is a state: one the service cannot take (another
        // version, key or site) is not an error but a strict start, so no pattern refuses it.
        (
            "PostingsRequest",
            "state",
            json!({"maxLength": crate::api::sites::STATE_MAX_CHARS}),
        ),
        (
            "VehicleClassBlock",
            "name",
            json!({"minLength": 1, "maxLength": CLASS_NAME_MAX_CHARS}),
        ),
        ("ClassTraffic", "weekday", profile.clone()),
        ("ClassTraffic", "weekend", profile),
        ("SpeedLimitsRequest", "gust_ladder", json!({"uniqueItems": true})),
        ("SpeedLimitsRequest", "gust_ladder_ms", json!({"uniqueItems": true})),
    ];
    for (schema, property, words) in keywords {
        match (target(doc, schema, property), words) {
            (Some(t), Value::Object(words)) => t.extend(words),
            _ => missing.push(format!("{schema}.{property}")),
        }
    }
    for r in RULES {
        for (schema, property) in r.at {
            let Some(t) = target(doc, schema, property) else {
                missing.push(format!("{schema}.{property}"));
                continue;
            };
            for key in ["minimum", "exclusiveMinimum", "maximum", "default"] {
                t.remove(key);
            }
            t.insert(
                if r.min_exclusive { "exclusiveMinimum" } else { "minimum" }.into(),
                number(r.min, r.integer),
            );
            t.insert("maximum".into(), number(r.max.value(limits), r.integer));
            if let Some(d) = r.default {
                t.insert("default".into(), number(d(), r.integer));
            }
        }
    }
    // A query parameter that is a time, as a reading's: the log's `since`.
    let since = doc
        .pointer_mut("/paths/~1sites~1{name}~1changes/get/parameters")
        .and_then(Value::as_array_mut)
        .and_then(|ps| ps.iter_mut().find(|p| p["name"] == "since"))
        .and_then(|p| p.get_mut("schema"))
        .and_then(Value::as_object_mut);
    match since {
        Some(schema) => {
            schema.insert("pattern".into(), json!(READING_TIME_PATTERN));
        }
        None => missing.push("/sites/{name}/changes ?since".into()),
    }
    // The log answers JSON or CSV, not a chart: its `format` names only those.
    let format = doc
        .pointer_mut("/paths/~1sites~1{name}~1changes/get/parameters")
        .and_then(Value::as_array_mut)
        .and_then(|ps| ps.iter_mut().find(|p| p["name"] == "format"));
    match format {
        Some(parameter) => {
            parameter["schema"] = json!({"type": "string", "enum": ["json", "csv"]});
        }
        None => missing.push("/sites/{name}/changes ?format".into()),
    }
    cross_field(doc);
    for c in COUNTS {
        for (schema, property) in c.at {
            let Some(t) = target(doc, schema, property) else {
                missing.push(format!("{schema}.{property}"));
                continue;
            };
            t.insert("minItems".into(), json!(c.min));
            match c.max {
                Some(m) => {
                    t.insert("maxItems".into(), json!(m.value(limits) as u64));
                }
                None => {
                    t.remove("maxItems");
                }
            }
        }
    }
    missing
}

/// The rules that span fields and that JSON Schema can state, written into the document's
/// request schemas: a road's coefficient exactly with class `custom`, a gust's rise time
/// exactly with a rising shape, an advisory's gust now or its ladder (one of the four spellings,
/// and a unit other than m/s only with a reading in it).
fn cross_field(doc: &mut Value) {
    // A field is given when it is present and not null (serde reads a null as left out).
    let given = |field: &str| json!({"required": [field], "properties": {field: {"not": {"type": "null"}}}});
    let is = |field: &str, values: &[&str]| json!({"required": [field], "properties": {field: {"enum": values}}});
    // Exactly both or neither: `when` holds and `then` is given, or neither holds.
    let together = |when: Value, then: Value| {
        json!({"oneOf": [
            {"allOf": [when.clone(), then.clone()]},
            {"not": {"anyOf": [when, then]}}
        ]})
    };
    let road = together(is("class", &["custom"]), given("roughness_coefficient_m3"));
    let gust = together(is("shape", &["ramp", "one_minus_cos"]), given("rise_time_s"));
    let advisory_gust = together(is("gust_shape", &["ramp", "one_minus_cos"]), given("gust_rise_time_s"));
    let reading = json!({"oneOf": [
        given("gust_speed_ms"),
        given("gust_ladder_ms"),
        given("gust_speed"),
        given("gust_ladder")
    ]});
    // A gust in m/s has no other unit beside it.
    let in_ms = json!({"anyOf": [
        {"not": {"anyOf": [given("gust_speed_ms"), given("gust_ladder_ms")]}},
        {"not": given("gust_unit")},
        is("gust_unit", &["m/s"])
    ]});
    let mut add = |schema: &str, rule: Value| {
        if let Some(t) = target(doc, schema, "") {
            let all = t.entry("allOf").or_insert_with(|| json!([]));
            if let Some(a) = all.as_array_mut() {
                a.push(rule);
            }
        }
    };
    // A road's coefficient exactly with class `custom` (the rule inside the block: code
    // generators cannot merge a rule on a property with the property's own schema) ...
    add("RoadBlock", road);
    // A class's traffic: `per_hour`, or both profiles.
    add(
        "ClassTraffic",
        json!({"oneOf": [
            {"allOf": [given("per_hour"), {"not": {"anyOf": [given("weekday"), given("weekend")]}}]},
            {"allOf": [{"not": given("per_hour")}, given("weekday"), given("weekend")]}
        ]}),
    );
    // ... and in a sweep whose `road_classes` are given, a coefficient exactly when one of them
    // is `custom`.
    let custom_row = json!({"required": ["road_classes"], "properties": {"road_classes": {"type": "array", "contains": {"const": "custom"}}}});
    let coefficient = json!({"required": ["road"], "properties": {"road": given("roughness_coefficient_m3")}});
    add(
        "SweepRequest",
        json!({"oneOf": [
            {"allOf": [given("road_classes"), together(custom_row.clone(), coefficient)]},
            {"not": given("road_classes")}
        ]}),
    );
    // Bisection only on a smooth road (`ops::check_bisect`): the road's class left out or
    // `none`, or `custom` with a zero coefficient; in a sweep, every row's class.
    let bisect = json!({"required": ["search"], "properties": {"search": is("method", &["bisect"])}});
    let zero = json!({"properties": {"roughness_coefficient_m3": {"const": 0}}});
    let smooth_block = json!({"anyOf": [
        {"not": given("class")},
        is("class", &["none"]),
        {"allOf": [is("class", &["custom"]), zero.clone()]}
    ]});
    let smooth = json!({"properties": {"road": smooth_block}});
    let smooth_rows = json!({"anyOf": [
        {"allOf": [{"not": given("road_classes")}, smooth.clone()]},
        {"allOf": [
            given("road_classes"),
            {"properties": {"road_classes": {"items": {"enum": ["none", "custom"]}}}},
            {"anyOf": [{"not": custom_row.clone()}, {"properties": {"road": zero}}]}
        ]}
    ]});
    for schema in [
        "AccidentSpeedRequest",
        "AccidentProbabilityRequest",
        "SpeedLimitsRequest",
    ] {
        add(schema, json!({"anyOf": [{"not": bisect.clone()}, smooth.clone()]}));
    }
    add("SweepRequest", json!({"anyOf": [{"not": bisect}, smooth_rows]}));
    add("GustBlock", gust);
    add("SpeedLimitsRequest", gust_in_its_unit());
    add("SpeedLimitsRequest", advisory_gust);
    add("SpeedLimitsRequest", reading);
    add("SpeedLimitsRequest", in_ms);
    add("ReadingBlock", json!({"oneOf": [given("gust_ms"), given("mean_ms")]}));
}

/// An advisory's gust readings within [`GUST_SPEED_MS`]'s top in the request's unit (m/s when
/// `gust_unit` is left out).
fn gust_in_its_unit() -> Value {
    use crate::model::advisory::GustUnit;
    const _: () = assert!(GUST_SPEED_MS.is_fixed());
    let top_ms = GUST_SPEED_MS.max_fixed();
    let within = |unit: GustUnit| {
        let top = top_ms / unit.ms_per_unit();
        json!({"properties": {
            "gust_speed": {"maximum": top},
            "gust_ladder": {"items": {"maximum": top}}
        }})
    };
    let mut branches = vec![json!({"allOf": [
        {"not": {"required": ["gust_unit"], "properties": {"gust_unit": {"not": {"type": "null"}}}}},
        within(GustUnit::MetresPerSecond)
    ]})];
    for unit in [
        GustUnit::MetresPerSecond,
        GustUnit::KilometresPerHour,
        GustUnit::MilesPerHour,
        GustUnit::Knots,
    ] {
        branches.push(json!({"allOf": [
            {"required": ["gust_unit"], "properties": {"gust_unit": {"enum": [unit.symbol()]}}},
            within(unit)
        ]}));
    }
    json!({"anyOf": branches})
}

fn number(v: f64, integer: bool) -> Value {
    if integer { json!(v as u64) } else { json!(v) }
}

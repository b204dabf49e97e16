//! Parameter files for any generated model (`--params FILE`): TOML or JSON (by the
//! extension; else TOML), values by parameter name. A table (a JSON object) prefixes
//! its keys with its name and `_`, so a record's fields read as `[tyre] jw = 4.5` or
//! `"tyre": {"jw": 4.5}` as well as `tyre_jw = 4.5`.
//!
//! Invariants: every key is a parameter of the model (an unknown one is an error with
//! the closest name), given once (`veh_m` beside `[veh] m`, or a JSON key twice, is an
//! error naming both places), every value a finite number; bounds are the model's to check
//! (`Params::validate`), after the file is applied.

use std::path::Path;

use crate::lfdm::Error;

/// The `(index, value)` pairs of the parameter file `path` for a model with the
/// parameters `names`.
pub fn load(path: &Path, names: &[&str]) -> Result<Vec<(usize, f64)>, Error> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Error(format!("{file}: {e}")))?;
    let json = path.extension().is_some_and(|e| e == "json");
    let mut flat: Vec<(String, String, Value)> = Vec::new();
    if json {
        let v: Json = serde_json::from_str(&text).map_err(|e| Error(format!("{file}: {e}")))?;
        let Json::Object(map) = v else {
            return Err(Error(format!("{file}: expected an object of parameters")));
        };
        flatten_json("", "", &map, &mut flat);
    } else {
        let t: toml::Table = toml::from_str(&text).map_err(|e| Error(format!("{file}: {e}")))?;
        flatten_toml("", "", &t, &mut flat);
    }
    let mut seen: std::collections::HashMap<&str, &str> = std::collections::HashMap::new();
    for (key, place, _) in &flat {
        if let Some(first) = seen.insert(key, place) {
            return Err(Error(format!(
                "{file}: `{key}` is given twice, as {first} and as {place}: which one is meant?"
            )));
        }
    }
    let mut out = Vec::new();
    for (key, _, v) in flat {
        let k = names
            .iter()
            .position(|n| *n == key)
            .ok_or_else(|| Error(format!("{file}: {}", unknown(&key, &key, names))))?;
        let x = match v {
            Value::Num(x) if x.is_finite() => x,
            Value::Num(x) => return Err(Error(format!("{file}: `{key}` = {x} is not finite"))),
            Value::Other(what) => {
                return Err(Error(format!("{file}: `{key}` is {what}, not a number")))
            }
        };
        out.push((k, x));
    }
    Ok(out)
}

/// The message for a key `key` naming the unknown parameter `name`, with the closest
/// of `names`.
pub fn unknown(key: &str, name: &str, names: &[&str]) -> String {
    let mut m = format!("`{key}`: no parameter `{name}` in this model");
    if let Some(s) = crate::scenario::did_you_mean(name, names.iter().copied()) {
        m.push_str(&format!(" (did you mean `{s}`?)"));
    }
    m
}

enum Value {
    Num(f64),
    Other(&'static str),
}

/// Flattens `t` into `(key, place, value)`: `place` says where the file gave it
/// (`veh_m`, `[veh] m`), for the error of a key given twice.
fn flatten_toml(
    prefix: &str,
    table: &str,
    t: &toml::Table,
    out: &mut Vec<(String, String, Value)>,
) {
    for (k, v) in t {
        let key = format!("{prefix}{k}");
        let place = if table.is_empty() {
            format!("`{k}`")
        } else {
            format!("`[{table}] {k}`")
        };
        let v = match v {
            toml::Value::Table(inner) => {
                let name = if table.is_empty() {
                    k.clone()
                } else {
                    format!("{table}.{k}")
                };
                flatten_toml(&format!("{key}_"), &name, inner, out);
                continue;
            }
            toml::Value::Float(x) => Value::Num(*x),
            toml::Value::Integer(i) => Value::Num(*i as f64),
            toml::Value::String(_) => Value::Other("a string"),
            toml::Value::Boolean(_) => Value::Other("a boolean"),
            toml::Value::Array(_) => Value::Other("an array"),
            toml::Value::Datetime(_) => Value::Other("a date"),
        };
        out.push((key, place, v));
    }
}

/// A JSON value whose objects keep every entry in file order: serde_json's own map keeps
/// the last of two equal keys without a word.
enum Json {
    Object(Vec<(String, Json)>),
    Num(f64),
    Other(&'static str),
}

impl<'de> serde::Deserialize<'de> for Json {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Json, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Json;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a JSON value")
            }
            fn visit_bool<E>(self, _: bool) -> Result<Json, E> {
                Ok(Json::Other("a boolean"))
            }
            fn visit_i64<E>(self, x: i64) -> Result<Json, E> {
                Ok(Json::Num(x as f64))
            }
            fn visit_u64<E>(self, x: u64) -> Result<Json, E> {
                Ok(Json::Num(x as f64))
            }
            fn visit_f64<E>(self, x: f64) -> Result<Json, E> {
                Ok(Json::Num(x))
            }
            fn visit_str<E>(self, _: &str) -> Result<Json, E> {
                Ok(Json::Other("a string"))
            }
            fn visit_unit<E>(self) -> Result<Json, E> {
                Ok(Json::Other("null"))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut a: A) -> Result<Json, A::Error> {
                while a.next_element::<serde::de::IgnoredAny>()?.is_some() {}
                Ok(Json::Other("an array"))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, mut a: A) -> Result<Json, A::Error> {
                let mut entries = Vec::new();
                while let Some((k, v)) = a.next_entry::<String, Json>()? {
                    entries.push((k, v));
                }
                Ok(Json::Object(entries))
            }
        }
        d.deserialize_any(V)
    }
}

/// As [`flatten_toml`], for JSON (`place` is `"veh_m"` or `"veh": {"m"}`).
fn flatten_json(
    prefix: &str,
    outer: &str,
    t: &[(String, Json)],
    out: &mut Vec<(String, String, Value)>,
) {
    for (k, v) in t {
        let key = format!("{prefix}{k}");
        let place = if outer.is_empty() {
            format!("`\"{k}\"`")
        } else {
            format!("`{outer}{{\"{k}\"}}`")
        };
        let v = match v {
            Json::Object(inner) => {
                flatten_json(&format!("{key}_"), &format!("{outer}\"{k}\": "), inner, out);
                continue;
            }
            Json::Num(x) => Value::Num(*x),
            Json::Other(what) => Value::Other(what),
        };
        out.push((key, place, v));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(name: &str, text: &str) -> (tempfile::TempDir, std::path::PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        (dir, p)
    }

    const NAMES: [&str; 3] = ["veh_a", "veh_m", "tyre_jw"];

    #[test]
    fn toml_and_json_by_name_and_by_table() {
        let (_d, p) = file("p.toml", "veh_a = 1.5\n[tyre]\njw = 4\n");
        let mut v = load(&p, &NAMES).unwrap();
        v.sort_by_key(|e| e.0);
        assert_eq!(v, vec![(0, 1.5), (2, 4.0)]);
        let (_d, p) = file("p.json", r#"{"veh": {"m": 1600.5}, "tyre_jw": 3.5}"#);
        let mut v = load(&p, &NAMES).unwrap();
        v.sort_by_key(|e| e.0);
        assert_eq!(v, vec![(1, 1600.5), (2, 3.5)]);
    }

    #[test]
    fn unknown_names_and_non_numbers_are_named() {
        let (_d, p) = file("p.toml", "veh_mm = 1.0\n");
        let e = load(&p, &NAMES).unwrap_err().0;
        assert!(
            e.contains("no parameter `veh_mm`") && e.contains("did you mean `veh_m`?"),
            "{e}"
        );
        let (_d, p) = file("p.json", r#"{"veh_a": "one"}"#);
        let e = load(&p, &NAMES).unwrap_err().0;
        assert!(e.contains("`veh_a` is a string, not a number"), "{e}");
        let (_d, p) = file("p.json", "{\"veh_a\": 1,}");
        assert!(load(&p, &NAMES).unwrap_err().0.contains("p.json"));
    }

    #[test]
    fn a_parameter_given_twice_names_both_places() {
        let (_d, p) = file("p.toml", "veh_m = 1700\n[veh]\nm = 1600\n");
        let e = load(&p, &NAMES).unwrap_err().0;
        // toml orders a table's keys: `[veh]` comes first.
        assert!(
            e.contains("`veh_m` is given twice, as `[veh] m` and as `veh_m`"),
            "{e}"
        );
        let (_d, p) = file("p.json", r#"{"veh_m": 1700, "veh_m": 1600}"#);
        let e = load(&p, &NAMES).unwrap_err().0;
        assert!(
            e.contains("`veh_m` is given twice, as `\"veh_m\"` and as `\"veh_m\"`"),
            "{e}"
        );
        let (_d, p) = file("p.json", r#"{"veh": {"m": 1}, "veh_m": 2}"#);
        let e = load(&p, &NAMES).unwrap_err().0;
        assert!(e.contains(r#"as `"veh": {"m"}` and as `"veh_m"`"#), "{e}");
        // Nested tables: `[veh.front]` reads as `veh_front_...`.
        let (_d, p) = file("p.toml", "[veh]\nm = 1\n");
        assert_eq!(load(&p, &NAMES).unwrap(), vec![(1, 1.0)]);
    }
}

//! Parameter files for any generated model (`--params FILE`): TOML or JSON (by the
//! extension; else TOML), values by parameter name. A table (a JSON object) prefixes
//! its keys with its name and `_`, so a record's fields read as `[tyre] jw = 4.5` or
//! `"tyre": {"jw": 4.5}` as well as `tyre_jw = 4.5`.
//!
//! Invariants: every key is a parameter of the model (an unknown one is an error with
//! the closest name), every value a finite number; bounds are the model's to check
//! (`Params::validate`), after the file is applied.

use std::path::Path;

use crate::lfdm::Error;

/// The `(index, value)` pairs of the parameter file `path` for a model with the
/// parameters `names`.
pub fn load(path: &Path, names: &[&str]) -> Result<Vec<(usize, f64)>, Error> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Error(format!("{file}: {e}")))?;
    let json = path.extension().is_some_and(|e| e == "json");
    let mut flat: Vec<(String, Value)> = Vec::new();
    if json {
        let v: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| Error(format!("{file}: {e}")))?;
        let serde_json::Value::Object(map) = v else {
            return Err(Error(format!("{file}: expected an object of parameters")));
        };
        flatten_json("", &map, &mut flat);
    } else {
        let t: toml::Table = toml::from_str(&text).map_err(|e| Error(format!("{file}: {e}")))?;
        flatten_toml("", &t, &mut flat);
    }
    let mut out = Vec::new();
    for (key, v) in flat {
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

fn flatten_toml(prefix: &str, t: &toml::Table, out: &mut Vec<(String, Value)>) {
    for (k, v) in t {
        let key = format!("{prefix}{k}");
        match v {
            toml::Value::Table(inner) => flatten_toml(&format!("{key}_"), inner, out),
            toml::Value::Float(x) => out.push((key, Value::Num(*x))),
            toml::Value::Integer(i) => out.push((key, Value::Num(*i as f64))),
            toml::Value::String(_) => out.push((key, Value::Other("a string"))),
            toml::Value::Boolean(_) => out.push((key, Value::Other("a boolean"))),
            toml::Value::Array(_) => out.push((key, Value::Other("an array"))),
            toml::Value::Datetime(_) => out.push((key, Value::Other("a date"))),
        }
    }
}

fn flatten_json(
    prefix: &str,
    t: &serde_json::Map<String, serde_json::Value>,
    out: &mut Vec<(String, Value)>,
) {
    for (k, v) in t {
        let key = format!("{prefix}{k}");
        match v {
            serde_json::Value::Object(inner) => flatten_json(&format!("{key}_"), inner, out),
            serde_json::Value::Number(n) => {
                out.push((key, Value::Num(n.as_f64().unwrap_or(f64::NAN))))
            }
            serde_json::Value::String(_) => out.push((key, Value::Other("a string"))),
            serde_json::Value::Bool(_) => out.push((key, Value::Other("a boolean"))),
            serde_json::Value::Array(_) => out.push((key, Value::Other("an array"))),
            serde_json::Value::Null => out.push((key, Value::Other("null"))),
        }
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
}

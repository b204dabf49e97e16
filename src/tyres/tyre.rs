//! Tyre property files (`.tir`, the TeimOrbit/ADAMS format): reading one into the
//! coefficients of the spec's Magic Formula (`model-spec/tyres/mf_tyre.model`, parameter
//! set `mf_tyre`), and evaluating it in steady state through the generated model
//! `mf_tyre_eval`.
//!
//! The reader accepts what real files contain: sections, `$` and `!` comments, quoted
//! strings of any case, Fortran numbers (`1e+006`), tables inside sections (`{pen fz}`
//! rows), CRLF, `MASS` in both `[UNITS]` and `[INERTIA]`. It identifies the model (FITTYP
//! 6/21 = MF 5.2, 61 = MF 6.1, 62 = MF 6.2; PAC2002 by `PROPERTY_FILE_FORMAT`), refuses
//! units other than SI, and fills absent keys by a stated policy (scaling factors 1,
//! PKY4 2, every other coefficient 0, a warning for each absent key the model's
//! equations use). A malformed file is an error at `file:line` naming the key; a
//! physically invalid set is refused by key, so that no car runs on a tyre that pushes
//! the wrong way or gives NaN.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use symdyn_models::ModelInfo;

/// Why a .tir file could not be used.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TirError {
    /// The file could not be read.
    #[error("cannot read {path}: {message}")]
    Read {
        /// The path given.
        path: String,
        /// The system's reason.
        message: String,
    },
    /// A line is not valid .tir syntax, or a value is unusable.
    #[error("{path}:{line}: {message}")]
    Syntax {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong (names the key where there is one).
        message: String,
    },
    /// The set as a whole cannot be used (model not identified, a required key absent,
    /// a physically invalid coefficient).
    #[error("{path}: {message}")]
    Invalid {
        /// The file.
        path: String,
        /// What is wrong, naming the key.
        message: String,
    },
}

/// A value of a .tir entry.
#[derive(Clone, Debug, PartialEq)]
pub enum TirValue {
    /// A number (Fortran notation accepted).
    Num(f64),
    /// A quoted string, as written (compare case-insensitively).
    Str(String),
}

/// One `KEY = value` line.
#[derive(Clone, Debug, PartialEq)]
pub struct TirEntry {
    /// The section it is in, upper case, without brackets (`""` before the first).
    pub section: String,
    /// The key, upper case.
    pub key: String,
    /// The value.
    pub value: TirValue,
    /// 1-based line number.
    pub line: usize,
}

/// A parsed .tir file: its entries in file order (table rows are skipped).
#[derive(Clone, Debug, PartialEq)]
pub struct TirFile {
    /// Where it was read from (for messages).
    pub path: String,
    /// The `KEY = value` entries.
    pub entries: Vec<TirEntry>,
}

/// Which Magic Formula a file is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TyreModel {
    /// MF 5.2 (FITTYP 6 or 21).
    Mf52,
    /// MF 6.1 (FITTYP 61).
    Mf61,
    /// MF 6.2 (FITTYP 62): the same steady-state equations as 6.1 here.
    Mf62,
    /// ADAMS PAC2002 (`PROPERTY_FILE_FORMAT = 'PAC2002'`): evaluated through MF 5.2.
    Pac2002,
}

impl TyreModel {
    /// Its name as users know it.
    pub fn name(self) -> &'static str {
        match self {
            TyreModel::Mf52 => "MF 5.2",
            TyreModel::Mf61 => "MF 6.1",
            TyreModel::Mf62 => "MF 6.2",
            TyreModel::Pac2002 => "PAC2002",
        }
    }

    /// The FITTYP the spec's equations switch on (PAC2002 takes the MF 5.2 path).
    pub fn fittyp(self) -> f64 {
        match self {
            TyreModel::Mf52 | TyreModel::Pac2002 => 6.0,
            TyreModel::Mf61 => 61.0,
            TyreModel::Mf62 => 62.0,
        }
    }

    /// Whether the equations take the book's alpha* = tan(alpha), gamma* = sin(gamma).
    pub fn star(self) -> bool {
        matches!(self, TyreModel::Mf52 | TyreModel::Pac2002)
    }
}

/// A tyre ready for the spec: the coefficients by field name of `mf_tyre`, and what the
/// reader noticed.
#[derive(Clone, Debug, PartialEq)]
pub struct Tyre {
    /// The file it came from.
    pub path: String,
    /// Which Magic Formula.
    pub model: TyreModel,
    /// Every field of the spec's parameter set, by name (the .tir key).
    pub coefficients: BTreeMap<String, f64>,
    /// Entries of the file that are informative only (dimensions, inertia, ...): shown by
    /// `symdyn tyre`, not used by the equations.
    pub info: BTreeMap<String, TirValue>,
    /// One line per absent key that the equations use, and per suspicious value.
    pub warnings: Vec<String>,
}

/// The generated steady-state evaluator of the spec's tyre.
pub fn eval_model() -> &'static ModelInfo {
    symdyn_models::find("mf_tyre_eval").expect("model-spec/tyres/mf_tyre_eval.model is generated")
}

/// The fields of the spec's parameter set `mf_tyre` (the .tir keys the equations read),
/// in declaration order, read from the generated evaluator so that the spec is the one
/// list.
pub fn fields() -> Vec<&'static str> {
    eval_model()
        .param_names
        .iter()
        .filter_map(|n| n.strip_prefix("tyre_"))
        .collect()
}

/// Reads and parses a .tir file.
pub fn read(path: &Path) -> Result<TirFile, TirError> {
    let bytes = std::fs::read(path).map_err(|e| TirError::Read {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    // Property files come from Windows tools too: Latin-1 comments are not an error, and
    // a UTF-8 byte-order mark is dropped before the bytes are decoded either way.
    let bytes = bytes
        .strip_prefix(&[0xef, 0xbb, 0xbf][..])
        .map(<[u8]>::to_vec)
        .unwrap_or(bytes);
    let text = String::from_utf8(bytes)
        .unwrap_or_else(|e| e.into_bytes().iter().map(|&b| b as char).collect());
    parse(&text, &path.display().to_string())
}

/// Parses .tir text; `path` is for messages only.
pub fn parse(text: &str, path: &str) -> Result<TirFile, TirError> {
    let err = |line: usize, message: String| TirError::Syntax {
        path: path.to_string(),
        line,
        message,
    };
    let mut entries: Vec<TirEntry> = Vec::new();
    let mut section = String::new();
    let mut in_table = false;
    // Windows editors save UTF-8 with a byte-order mark.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    for (i, raw) in text.split('\n').enumerate() {
        let line_no = i + 1;
        let line = raw.strip_suffix('\r').unwrap_or(raw);
        let trimmed = line.trim_start();
        if trimmed.starts_with('!') {
            continue;
        }
        let body = strip_comment(line).trim();
        if body.is_empty() {
            continue;
        }
        if let Some(rest) = body.strip_prefix('[') {
            let Some(name) = rest.strip_suffix(']') else {
                return Err(err(
                    line_no,
                    format!("section header `{body}` lacks its `]`"),
                ));
            };
            let name = name.trim();
            if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                return Err(err(line_no, format!("bad section name `[{name}]`")));
            }
            section = name.to_ascii_uppercase();
            in_table = false;
            continue;
        }
        if body.starts_with('{') {
            if !body.ends_with('}') {
                return Err(err(
                    line_no,
                    format!("table header `{body}` lacks its `}}`"),
                ));
            }
            in_table = true;
            continue;
        }
        let Some((key, value)) = body.split_once('=') else {
            if in_table && body.split_whitespace().all(|w| parse_number(w).is_some()) {
                continue;
            }
            return Err(err(
                line_no,
                format!("expected `KEY = value`, found `{}`", truncate(body)),
            ));
        };
        in_table = false;
        let key = key.trim();
        if key.is_empty() || !key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(err(line_no, format!("bad key `{}`", truncate(key))));
        }
        let key = key.to_ascii_uppercase();
        let value = value.trim();
        let value = if let Some(q) = value.strip_prefix('\'') {
            let Some(s) = q.strip_suffix('\'') else {
                return Err(err(
                    line_no,
                    format!("{key}: unterminated string `{}`", truncate(value)),
                ));
            };
            TirValue::Str(s.trim().to_string())
        } else {
            match parse_number(value) {
                Some(v) if v.is_finite() => TirValue::Num(v),
                Some(v) => return Err(err(line_no, format!("{key}: the value {v} is not finite"))),
                None if value.is_empty() => {
                    return Err(err(line_no, format!("{key}: no value after `=`")))
                }
                None => {
                    return Err(err(
                        line_no,
                        format!(
                            "{key}: `{}` is neither a number nor a quoted string",
                            truncate(value)
                        ),
                    ))
                }
            }
        };
        if let Some(prev) = entries
            .iter()
            .find(|e| e.section == section && e.key == key)
        {
            return Err(err(
                line_no,
                format!(
                    "{key}: given twice in [{section}] (first at line {})",
                    prev.line
                ),
            ));
        }
        entries.push(TirEntry {
            section: section.clone(),
            key,
            value,
            line: line_no,
        });
    }
    Ok(TirFile {
        path: path.to_string(),
        entries,
    })
}

/// The line up to its first `$` outside a quoted string.
fn strip_comment(line: &str) -> &str {
    let mut quoted = false;
    for (i, c) in line.char_indices() {
        match c {
            '\'' => quoted = !quoted,
            '$' if !quoted => return &line[..i],
            _ => {}
        }
    }
    line
}

fn truncate(s: &str) -> String {
    if s.chars().count() > 40 {
        format!("{}…", s.chars().take(40).collect::<String>())
    } else {
        s.to_string()
    }
}

/// A number in Fortran or C notation: `1e+006`, `2.6509e-006`, `1.5D3`, `-0.0`, `.5`.
fn parse_number(s: &str) -> Option<f64> {
    let s = s.trim();
    if s.is_empty() || s.len() > 64 {
        return None;
    }
    // Rust's parser takes `inf` and `nan`; a property file never means them.
    if !s
        .chars()
        .all(|c| c.is_ascii_digit() || matches!(c, '+' | '-' | '.' | 'e' | 'E' | 'd' | 'D'))
    {
        return None;
    }
    s.replace(['d', 'D'], "e").parse().ok()
}

impl TirFile {
    /// The entry of `key` outside `[UNITS]` (where `MASS` means the unit of mass).
    pub fn get(&self, key: &str) -> Option<&TirEntry> {
        self.entries
            .iter()
            .find(|e| e.key == key && e.section != "UNITS")
    }

    /// The entry of `key` in `section`.
    pub fn get_in(&self, section: &str, key: &str) -> Option<&TirEntry> {
        self.entries
            .iter()
            .find(|e| e.section == section && e.key == key)
    }

    fn invalid(&self, message: String) -> TirError {
        TirError::Invalid {
            path: self.path.clone(),
            message,
        }
    }

    fn at(&self, e: &TirEntry, message: String) -> TirError {
        TirError::Syntax {
            path: self.path.clone(),
            line: e.line,
            message,
        }
    }

    /// Which Magic Formula the file is.
    pub fn model(&self) -> Result<TyreModel, TirError> {
        if let Some(e) = self.get("FITTYP") {
            return match e.value {
                TirValue::Num(v) if v == 6.0 || v == 21.0 => Ok(TyreModel::Mf52),
                TirValue::Num(61.0) => Ok(TyreModel::Mf61),
                TirValue::Num(62.0) => Ok(TyreModel::Mf62),
                TirValue::Num(5.0) => Err(self.at(
                    e,
                    "FITTYP = 5 is MF-Tyre 5.0, which symdyn does not implement (5.2 = 6 or 21, 6.1 = 61, 6.2 = 62)".into(),
                )),
                _ => Err(self.at(
                    e,
                    format!(
                        "FITTYP = {}: not a Magic Formula symdyn knows (6 or 21 = MF 5.2, 61 = MF 6.1, 62 = MF 6.2)",
                        show(&e.value)
                    ),
                )),
            };
        }
        match self.get("PROPERTY_FILE_FORMAT").map(|e| &e.value) {
            Some(TirValue::Str(s)) if s.eq_ignore_ascii_case("PAC2002") => Ok(TyreModel::Pac2002),
            Some(v) => Err(self.invalid(format!(
                "no FITTYP, and PROPERTY_FILE_FORMAT = {} is not 'PAC2002': cannot tell which Magic Formula this is",
                show(v)
            ))),
            None => Err(self.invalid(
                "neither FITTYP nor PROPERTY_FILE_FORMAT: cannot tell which Magic Formula this is".into(),
            )),
        }
    }

    /// Checks `[UNITS]`: SI only (both `'radian'` and `'radians'`), anything else refused
    /// by key (converting the coefficients of an angle unit is not well defined).
    fn check_units(&self) -> Result<(), TirError> {
        let accepted: &[(&str, &[&str])] = &[
            ("LENGTH", &["meter", "metre", "m"]),
            ("FORCE", &["newton", "n"]),
            ("ANGLE", &["radian", "radians", "rad"]),
            ("MASS", &["kg", "kilogram"]),
            ("TIME", &["second", "sec", "s"]),
            ("PRESSURE", &["pascal", "pa"]),
        ];
        for e in self.entries.iter().filter(|e| e.section == "UNITS") {
            let Some((_, ok)) = accepted.iter().find(|(k, _)| *k == e.key) else {
                continue;
            };
            let fine = matches!(&e.value, TirValue::Str(s) if ok.iter().any(|o| s.eq_ignore_ascii_case(o)));
            if !fine {
                return Err(self.at(
                    e,
                    format!(
                        "{} = {}: symdyn reads SI property files only ({}); convert the file",
                        e.key,
                        show(&e.value),
                        ok.iter()
                            .map(|o| format!("'{o}'"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The tyre for the spec: every field of `fields` from the file or by the policy for
    /// absent keys, then the physical checks.
    pub fn tyre(&self, fields: &[&str]) -> Result<Tyre, TirError> {
        let model = self.model()?;
        self.check_units()?;
        let mut coefficients = BTreeMap::new();
        let mut warnings = Vec::new();
        let mut from_mfeval: Vec<String> = Vec::new();
        let mut used_lines = std::collections::HashSet::new();
        for &k in fields {
            let mut all = self
                .entries
                .iter()
                .filter(|e| e.key == k && e.section != "UNITS");
            if let (Some(a), Some(b)) = (all.next(), all.next()) {
                return Err(self.at(
                    b,
                    format!(
                        "{k} is given in [{}] (line {}) and again in [{}]: which one the equations should use is ambiguous",
                        a.section, a.line, b.section
                    ),
                ));
            }
            let entry = self.get(k).or_else(|| match k {
                // PAC2002's names of the pressures.
                "INFLPRES" => self.get_in("TIRE_CONDITIONS", "IP"),
                "NOMPRES" => self.get_in("TIRE_CONDITIONS", "IP_NOM"),
                _ => None,
            });
            let value = match (k, entry) {
                ("FITTYP", _) => model.fittyp(),
                ("TYRESIDE", Some(e)) => match &e.value {
                    TirValue::Str(s) if s.eq_ignore_ascii_case("left") => 1.0,
                    TirValue::Str(s) if s.eq_ignore_ascii_case("right") => -1.0,
                    v => {
                        return Err(self.at(
                            e,
                            format!("TYRESIDE = {}: expected 'LEFT' or 'RIGHT'", show(v)),
                        ))
                    }
                },
                (_, Some(e)) => match &e.value {
                    TirValue::Num(v) => {
                        used_lines.insert(e.line);
                        *v
                    }
                    v => return Err(self.at(e, format!("{k} = {}: expected a number", show(v)))),
                },
                (_, None) => match mfeval_default(k) {
                    Some(v) => {
                        from_mfeval.push(format!("{k} = {v}"));
                        v
                    }
                    None => {
                        let (v, why) = absent(k, model);
                        if let Some(why) = why {
                            warnings.push(format!("{k} is absent: {why}"));
                        }
                        match v {
                            Some(v) => v,
                            None => {
                                return Err(self.invalid(format!(
                                    "{k} is absent, and the equations cannot do without it"
                                )))
                            }
                        }
                    }
                },
            };
            coefficients.insert(k.to_string(), value);
        }
        // An absent nominal pressure is the inflation pressure (and the other way round):
        // then dpi = 0 and the pressure terms vanish, as in a file without them.
        let has = |k: &str, alt: &str| {
            self.get(k).is_some() || self.get_in("TIRE_CONDITIONS", alt).is_some()
        };
        let mut pressure = |given: &str, other: &str| {
            let v = coefficients[given];
            coefficients.insert(other.to_string(), v);
            // The policy's 220000 Pa is not what the equations get here: say what they do.
            for w in warnings.iter_mut().filter(|w| w.starts_with(other)) {
                *w = format!("{other} is absent: taken as {given} = {v} Pa (dpi = 0)");
            }
        };
        match (has("INFLPRES", "IP"), has("NOMPRES", "IP_NOM")) {
            (true, false) => pressure("INFLPRES", "NOMPRES"),
            (false, true) => pressure("NOMPRES", "INFLPRES"),
            _ => {}
        }
        if !from_mfeval.is_empty() {
            // One line, not one per key: a file without a combined-slip block lacks most
            // of them at once.
            warnings.push(format!(
                "combined slip and rolling resistance: {} of the file's keys are absent and take MFeval 4.3.1's defaults (TNO's example tyre), as MFeval does: {}",
                from_mfeval.len(),
                from_mfeval.join(", ")
            ));
        }
        self.check_extra_keys(model, fields, &mut warnings)?;
        let info = self
            .entries
            .iter()
            .filter(|e| e.section != "UNITS" && !fields.contains(&e.key.as_str()))
            .map(|e| (e.key.clone(), e.value.clone()))
            .collect();
        let tyre = Tyre {
            path: self.path.clone(),
            model,
            coefficients,
            info,
            warnings,
        };
        tyre.check_physics(self)?;
        Ok(tyre)
    }
}

fn show(v: &TirValue) -> String {
    match v {
        TirValue::Num(x) => format!("{x}"),
        TirValue::Str(s) => format!("'{s}'"),
    }
}

/// Keys of MF 6.x that MF 5.2 and PAC2002 files do not have: their absence is normal there
/// (their terms are not part of those models; the value 0 removes them).
const NOT_IN_MF52: &[&str] = &[
    "PEY5", "PKY4", "PKY5", "PKY6", "PKY7", "PPX1", "PPX2", "PPX3", "PPX4", "PPY1", "PPY2", "PPY3",
    "PPY4", "PPY5", "PPZ1", "PPZ2", "PPMX1", "RBX3", "RBY4", "QDZ10", "QDZ11", "QSX4", "QSX5",
    "QSX6", "QSX7", "QSX8", "QSX9", "QSX10", "QSX11", "QSX12", "QSX13", "QSX14", "QSY5", "QSY6",
    "QSY7", "QSY8", "INFLPRES", "NOMPRES", "PRESMIN", "PRESMAX", "LKYC", "LKZC", "LVMX",
];

/// The policy for an absent key: its value (`None` when the equations cannot do without
/// it) and the warning (`None` when the key is not part of the file's model).
fn absent(k: &str, model: TyreModel) -> (Option<f64>, Option<String>) {
    let normal = match model {
        TyreModel::Mf52 | TyreModel::Pac2002 => NOT_IN_MF52.contains(&k),
        TyreModel::Mf61 | TyreModel::Mf62 => k == "PHY3",
    };
    let warn = |what: &str| (!normal).then(|| what.to_string());
    match k {
        "FNOMIN" | "UNLOADED_RADIUS" => (None, None),
        "TYRESIDE" => (Some(1.0), warn("taken as 'LEFT'")),
        "LONGVL" => (Some(16.7), warn("taken as 16.7 m/s")),
        "VXLOW" => (Some(1.0), warn("taken as 1 m/s")),
        "INFLPRES" | "NOMPRES" => (Some(220_000.0), warn("taken as 220000 Pa (dpi = 0)")),
        "PRESMIN" | "FZMIN" | "KPUMIN" | "ALPMIN" | "CAMMIN" => {
            (Some(f64::NEG_INFINITY), warn("no lower limit"))
        }
        "PRESMAX" | "FZMAX" | "KPUMAX" | "ALPMAX" | "CAMMAX" => {
            (Some(f64::INFINITY), warn("no upper limit"))
        }
        "PKY4" => (Some(2.0), warn("taken as 2")),
        _ if k.starts_with('L') => (Some(1.0), warn("scaling factor taken as 1")),
        _ => (Some(0.0), warn("taken as 0")),
    }
}

/// Refuses coefficient sets no car should run on: a cornering stiffness of the wrong sign
/// (PKY1 > 0 in ISO-W pushes the car out of the turn), no friction or slip stiffness,
/// non-positive shape factors, no load or no slip range to give a force in. `get` reads
/// a coefficient by its .tir key; the error is the key and why. The reader runs it on a
/// file, the scenario again on the parameters after every override.
// `!(x < 0.0)` on purpose: NaN must fail every check, which `x >= 0.0` would not.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
pub fn check_coefficients(get: impl Fn(&str) -> f64) -> Result<(), (&'static str, String)> {
    let bad = |key: &'static str, why: &str| Err((key, why.to_string()));
    for k in [
        "FNOMIN",
        "UNLOADED_RADIUS",
        "LONGVL",
        "VXLOW",
        "NOMPRES",
        "LFZO",
    ] {
        // NaN is refused too.
        if get(k).is_nan() || get(k) <= 0.0 {
            return bad(k, "must be positive");
        }
    }
    // `!(x < 0)` and the like: NaN fails every check.
    if !(get("PKY1") < 0.0) {
        return bad(
            "PKY1",
            "the cornering stiffness must be negative in ISO-W (alpha > 0 gives Fy < 0); this set would push the car out of every turn",
        );
    }
    if !(get("PKY2") > 0.0) {
        return bad(
            "PKY2",
            "the load at which the cornering stiffness peaks must be positive (it divides Fz / Fz0)",
        );
    }
    if !(get("PDX1") * get("LMUX") != 0.0) {
        return bad(
            "PDX1",
            "no longitudinal friction at the nominal load (mux = PDX1 LMUX = 0)",
        );
    }
    if !(get("PDY1") * get("LMUY") != 0.0) {
        return bad(
            "PDY1",
            "no lateral friction at the nominal load (muy = PDY1 LMUY = 0)",
        );
    }
    if !(get("PKX1") * get("LKX") > 0.0) {
        return bad(
            "PKX1",
            "the longitudinal slip stiffness must be positive (kappa > 0 drives)",
        );
    }
    for k in ["PCX1", "PCY1"] {
        if !(get(k) > 0.0) {
            return bad(k, "a shape factor C must be positive");
        }
    }
    if !(get("FZMAX") > 0.0) {
        return bad(
            "FZMAX",
            "the load is clamped to FZMAX, so a tyre with FZMAX <= 0 gives no force",
        );
    }
    for (lo, hi) in [
        ("FZMIN", "FZMAX"),
        ("KPUMIN", "KPUMAX"),
        ("ALPMIN", "ALPMAX"),
        ("CAMMIN", "CAMMAX"),
        ("PRESMIN", "PRESMAX"),
    ] {
        if !(get(lo) <= get(hi)) {
            return bad(
                lo,
                &format!("the range's minimum exceeds {hi} = {}", get(hi)),
            );
        }
    }
    // The slips are clamped to these ranges: a range that is one point, or that misses
    // zero slip, leaves a tyre that gives no (or a constant) force.
    for (lo, hi, what) in [
        ("ALPMIN", "ALPMAX", "slip-angle"),
        ("KPUMIN", "KPUMAX", "longitudinal-slip"),
    ] {
        if !(get(lo) < get(hi)) {
            return bad(
                lo,
                &format!("the {what} range [{lo}, {hi}] is empty (= {hi}): the tyre would give one force at every slip"),
            );
        }
        if !(get(lo) <= 0.0 && get(hi) >= 0.0) {
            return bad(
                lo,
                &format!(
                    "the {what} range [{}, {}] must contain zero slip",
                    get(lo),
                    get(hi)
                ),
            );
        }
    }
    Ok(())
}

/// MFeval 4.3.1's value of an absent combined-slip or rolling-resistance key (its
/// `readTIR` defaults: TNO's example tyre). Without them a file with no combined-slip
/// block would run with Gxa = Gyk = 1, both forces reaching their pure-slip peaks at once,
/// and without rolling resistance; with them symdyn evaluates such a file as MFeval does.
fn mfeval_default(k: &str) -> Option<f64> {
    Some(match k {
        "RBX1" => 20.0,
        "RBX2" => 15.0,
        "RCX1" => 1.0,
        "RBY1" => 10.0,
        "RBY2" => 10.0,
        "RCY1" => 1.0,
        "RVY4" => 20.0,
        "RVY5" => 2.0,
        "RVY6" => 10.0,
        "QSY1" => 0.01,
        "QSY3" => 4.0e-4,
        "QSY4" => 4.0e-5,
        "QSY7" => 0.85,
        "QSY8" => -0.4,
        "RBX3" | "REX1" | "REX2" | "RHX1" | "RBY3" | "RBY4" | "REY1" | "REY2" | "RHY1" | "RHY2"
        | "RVY1" | "RVY2" | "RVY3" | "QSY2" | "QSY5" | "QSY6" => 0.0,
        _ => return None,
    })
}

/// Keys of real property files that the steady-state equations do not read: headers,
/// units, dimensions, inertia, the vertical and structural models, the contact patch,
/// turn slip, relaxation, MF-Swift and the ADAMS extras (MFeval 4.3.1's `readTIR` list,
/// PAC2002's and Chrono's). Any other key is reported with the closest known one.
const INFO_KEYS: &[&str] = &[
    "FILE_TYPE",
    "FILE_VERSION",
    "FILE_FORMAT",
    "LENGTH",
    "FORCE",
    "ANGLE",
    "MASS",
    "TIME",
    "PRESSURE",
    "PROPERTY_FILE_FORMAT",
    "FUNCTION_NAME",
    "USER_SUB_ID",
    "N_TIRE_STATES",
    "USE_MODE",
    "HMAX_LOCAL",
    "TIME_SWITCH_INTEG",
    "SWITCH_INTEG",
    "ROAD_INCREMENT",
    "ROAD_DIRECTION",
    "CONTACT_MODEL",
    "TYRE_VERSION",
    "MF_VERSION",
    "WIDTH",
    "ASPECT_RATIO",
    "RIM_RADIUS",
    "RIM_WIDTH",
    "MASS1",
    "IXX",
    "IYY",
    "BELT_MASS",
    "BELT_IXX",
    "BELT_IYY",
    "MBELT",
    "GRAVITY",
    "VERTICAL_STIFFNESS",
    "VERTICAL_DAMPING",
    "MC_CONTOUR_A",
    "MC_CONTOUR_B",
    "BREFF",
    "DREFF",
    "FREFF",
    "Q_RE0",
    "Q_V1",
    "Q_V2",
    "Q_FZ2",
    "Q_FCX",
    "Q_FCY",
    "Q_FCY2",
    "Q_CAM",
    "Q_CAM1",
    "Q_CAM2",
    "Q_CAM3",
    "Q_FYS1",
    "Q_FYS2",
    "Q_FYS3",
    "PFZ1",
    "BOTTOM_OFFST",
    "BOTTOM_STIFF",
    "BOTTOM_TRNSF",
    "LONGITUDINAL_STIFFNESS",
    "LATERAL_STIFFNESS",
    "YAW_STIFFNESS",
    "FREQ_LONG",
    "FREQ_LAT",
    "FREQ_YAW",
    "FREQ_WINDUP",
    "DAMP_LONG",
    "DAMP_LAT",
    "DAMP_YAW",
    "DAMP_WINDUP",
    "DAMP_RESIDUAL",
    "DAMP_VLOW",
    "Q_BVX",
    "Q_BVT",
    "PCFX1",
    "PCFX2",
    "PCFX3",
    "PCFY1",
    "PCFY2",
    "PCFY3",
    "PCMZ1",
    "Q_RA1",
    "Q_RA2",
    "Q_RB1",
    "Q_RB2",
    "ELLIPS_SHIFT",
    "ELLIPS_LENGTH",
    "ELLIPS_HEIGHT",
    "ELLIPS_ORDER",
    "ELLIPS_MAX_STEP",
    "ELLIPS_NWIDTH",
    "ELLIPS_NLENGTH",
    "ENV_C1",
    "ENV_C2",
    "Q_A1",
    "Q_A2",
    "PDXP1",
    "PDXP2",
    "PDXP3",
    "PKYP1",
    "PDYP1",
    "PDYP2",
    "PDYP3",
    "PDYP4",
    "PHYP1",
    "PHYP2",
    "PHYP3",
    "PHYP4",
    "PECP1",
    "PECP2",
    "QDTP1",
    "QCRP1",
    "QCRP2",
    "QBRP1",
    "QDRP1",
    "QDRP2",
    "PTX1",
    "PTX2",
    "PTX3",
    "PTY1",
    "PTY2",
    "QTZ1",
    "LMP",
    "LGYR",
    "LSGKP",
    "LSGAL",
    "LKG",
    "LCZ",
    "LIP",
    "LMUV",
    "LGAX",
    "LGAY",
    "LGAZ",
    "QPX1",
    "IP",
    "IP_NOM",
    "QFZ1",
    "QFZ2",
    "QFZ3",
    "QPZ1",
    "QV1",
    "QV2",
    "QRE0",
    "QA1",
    "QA2",
    "QBVX",
    "QBVT",
    "FE_METHOD",
];

/// The camber scale factors of MF 5.2 / PAC2002, which symdyn's equations do not apply
/// (MFeval's MF 5.2 path, the reference, does not either).
const CAMBER_SCALES: &[&str] = &["LGAX", "LGAY", "LGAZ"];

impl TirFile {
    /// The keys outside the equations' fields: a camber scale other than 1 is refused
    /// (it would be dropped), a key of MF 6.x in an MF 5.2/PAC2002 file with a value other
    /// than its neutral one is reported with what the 5.2 equations do with it, and an
    /// unknown key is reported with the closest known one (a misspelt coefficient would
    /// otherwise be filled by the absent-key policy without a word).
    fn check_extra_keys(
        &self,
        model: TyreModel,
        fields: &[&str],
        warnings: &mut Vec<String>,
    ) -> Result<(), TirError> {
        for e in self.entries.iter().filter(|e| e.section != "UNITS") {
            let k = e.key.as_str();
            if CAMBER_SCALES.contains(&k) {
                if !matches!(e.value, TirValue::Num(v) if v == 1.0) {
                    return Err(self.at(
                        e,
                        format!(
                            "{k} = {}: symdyn's MF 5.2/PAC2002 equations do not apply the camber scale factors LGAX, LGAY, LGAZ (nor does MFeval, the reference); set {k} = 1 and scale the camber coefficients themselves (PKY3, PVY3, PHY3, PEY3, QBZ4, QDZ3, QDZ8, ...)",
                            show(&e.value)
                        ),
                    ));
                }
                continue;
            }
            if model.star() && NOT_IN_MF52.contains(&k) {
                let neutral = absent(k, TyreModel::Mf61).0;
                let given = match e.value {
                    TirValue::Num(v) => v,
                    _ => continue,
                };
                if neutral != Some(given)
                    && !matches!(k, "INFLPRES" | "NOMPRES" | "PRESMIN" | "PRESMAX")
                {
                    let what = if k.starts_with("QSY") {
                        "the MF 5.2 rolling resistance does not use it".to_string()
                    } else {
                        "the MF 5.2 equations apply it as MF 6.1 does".to_string()
                    };
                    warnings.push(format!(
                        "{k} = {given} (line {}): not a key of {}; {what}",
                        e.line,
                        model.name()
                    ));
                }
                continue;
            }
            if fields.contains(&k) || INFO_KEYS.contains(&k) || k == "FITTYP" {
                continue;
            }
            let closest = fields
                .iter()
                .chain(INFO_KEYS)
                .map(|c| (strsim::levenshtein(k, c), *c))
                .min()
                .filter(|(d, c)| *d <= 2 && *d < c.len().max(k.len()));
            warnings.push(match closest {
                Some((_, c)) => format!(
                    "{k}: unknown key, did you mean {c}? (line {}, not used)",
                    e.line
                ),
                None => format!("{k}: unknown key (line {}, not used)", e.line),
            });
        }
        Ok(())
    }
}

impl Tyre {
    /// The coefficient `k` (a field of the spec's set).
    pub fn get(&self, k: &str) -> f64 {
        self.coefficients.get(k).copied().unwrap_or(f64::NAN)
    }

    /// Refuses sets no car should run on, naming the key and its line in `file`.
    fn check_physics(&self, file: &TirFile) -> Result<(), TirError> {
        check_coefficients(|k| self.get(k)).map_err(|(key, why)| {
            let place = file
                .get(key)
                .map(|e| format!("line {}: ", e.line))
                .unwrap_or_default();
            file.invalid(format!("{place}{key} = {}: {why}", self.get(key)))
        })
    }

    /// The evaluator's parameter vector: its defaults with this tyre's coefficients and
    /// road friction `mu`.
    pub fn eval_params(&self, mu: f64) -> Vec<f64> {
        let m = eval_model();
        m.param_names
            .iter()
            .zip(m.param_defaults)
            .map(|(n, d)| match n.strip_prefix("tyre_") {
                Some(k) => self.coefficients.get(k).copied().unwrap_or(*d),
                None if *n == "mu" => mu,
                None => *d,
            })
            .collect()
    }

    /// The steady-state tyre at one operating point: the evaluator's outputs (Fx, Fy, Mz,
    /// Mx, My, then mux, muy, Kya, Kxk, t, Mzr, SHx, SHy; ISO-W).
    pub fn eval(&self, p: &[f64], point: &OperatingPoint) -> Vec<f64> {
        let m = eval_model();
        let x = vec![0.0; m.n_states()];
        let u = point.inputs();
        let mut y = vec![0.0; m.n_outputs()];
        (m.outputs)(0.0, &x, &u, p, &mut y).expect("shapes are the model's own");
        y
    }

    /// `eval`, with the Jacobian of the outputs with respect to (Fz, kappa, alpha, gamma,
    /// Vx, P), row-major.
    pub fn eval_jacobian(&self, p: &[f64], point: &OperatingPoint) -> Vec<f64> {
        let m = eval_model();
        let x = vec![0.0; m.n_states()];
        let u = point.inputs();
        let mut d = vec![0.0; m.n_outputs() * m.n_inputs()];
        (m.output_input_jacobian)(0.0, &x, &u, p, &mut d).expect("shapes are the model's own");
        d
    }

    /// The nominal operating point: FNOMIN, no slip, LONGVL, INFLPRES.
    pub fn nominal(&self) -> OperatingPoint {
        OperatingPoint {
            fz: self.get("FNOMIN"),
            kappa: 0.0,
            alpha: 0.0,
            gamma: 0.0,
            vx: self.get("LONGVL"),
            p: self.get("INFLPRES"),
        }
    }

    /// Evaluates the tyre over a range of loads and slips and refuses it if any force is
    /// not finite: a set that gives NaN is found here, not in a simulation.
    pub fn check_finite(&self) -> Result<(), TirError> {
        let p = self.eval_params(1.0);
        let n = self.nominal();
        for fz_rel in [0.0, 0.05, 0.5, 1.0, 2.0] {
            for kappa in [-1.0, -0.1, 0.0, 0.1, 1.0] {
                for alpha in [-0.5, -0.05, 0.0, 0.05, 0.5] {
                    for gamma in [-0.05, 0.0, 0.05] {
                        let pt = OperatingPoint {
                            fz: fz_rel * n.fz,
                            kappa,
                            alpha,
                            gamma,
                            ..n
                        };
                        let y = self.eval(&p, &pt);
                        let names = eval_model().output_names;
                        if let Some(k) = (0..5).find(|&k| !y[k].is_finite()) {
                            return Err(TirError::Invalid {
                                path: self.path.clone(),
                                message: format!(
                                    "{} is {} at Fz = {} N, kappa = {kappa}, alpha = {alpha}, gamma = {gamma}: the coefficients do not make a usable tyre",
                                    names[k], y[k], pt.fz
                                ),
                            });
                        }
                    }
                }
            }
        }
        Ok(())
    }
}

impl OperatingPoint {
    /// The evaluator's input vector (Fz, kappa, alpha, gamma, Vx, P).
    pub fn inputs(&self) -> [f64; 6] {
        [self.fz, self.kappa, self.alpha, self.gamma, self.vx, self.p]
    }
}

/// One steady-state operating point of a tyre (SI, ISO-W).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OperatingPoint {
    /// Vertical load \[N\].
    pub fz: f64,
    /// Longitudinal slip (> 0 driving).
    pub kappa: f64,
    /// Slip angle \[rad\].
    pub alpha: f64,
    /// Inclination angle \[rad\].
    pub gamma: f64,
    /// Wheel-centre speed \[m/s\].
    pub vx: f64,
    /// Inflation pressure \[Pa\].
    pub p: f64,
}

/// Reads a .tir file into a checked tyre (syntax, model, units, absent keys, physics and
/// a finite evaluation).
pub fn load(path: &Path) -> Result<Tyre, TirError> {
    let file = read(path)?;
    let tyre = file.tyre(&fields())?;
    tyre.check_finite()?;
    Ok(tyre)
}

/// The path of a .tir file given in a scenario: relative paths resolve against `base`.
pub fn resolve(base: Option<&Path>, given: &str) -> PathBuf {
    let p = PathBuf::from(given);
    match base {
        Some(b) if p.is_relative() => b.join(p),
        _ => p,
    }
}

/// Why a grid could not be evaluated.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GridError {
    /// The grid file could not be read.
    #[error("cannot read {path}: {message}")]
    Read {
        /// The path given.
        path: String,
        /// The reason.
        message: String,
    },
    /// A required column is missing.
    #[error("{path}: no column `{column}` (the grid needs fz_rel, kappa, alpha, gamma; vx and p are optional)")]
    Column {
        /// The file.
        path: String,
        /// The missing column.
        column: String,
    },
    /// A cell is not a finite number.
    #[error("{path}: row {row}, column `{column}`: `{value}` is not a finite number")]
    Cell {
        /// The file.
        path: String,
        /// 1-based data row (the header is row 0).
        row: usize,
        /// The column.
        column: String,
        /// The cell's text.
        value: String,
    },
}

/// The operating points of a grid CSV (`fz_rel, kappa, alpha, gamma`, optional `vx`
/// \[m/s\] and `p` \[Pa\], defaults LONGVL and INFLPRES): Fz = fz_rel FNOMIN.
pub fn read_grid(path: &Path, tyre: &Tyre) -> Result<Vec<OperatingPoint>, GridError> {
    let p = path.display().to_string();
    let mut rd = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|e| GridError::Read {
            path: p.clone(),
            message: e.to_string(),
        })?;
    let headers = rd
        .headers()
        .map_err(|e| GridError::Read {
            path: p.clone(),
            message: e.to_string(),
        })?
        .clone();
    let col = |name: &str| headers.iter().position(|h| h.eq_ignore_ascii_case(name));
    let need = |name: &str| {
        col(name).ok_or_else(|| GridError::Column {
            path: p.clone(),
            column: name.to_string(),
        })
    };
    let (cf, ck, ca, cg) = (
        need("fz_rel")?,
        need("kappa")?,
        need("alpha")?,
        need("gamma")?,
    );
    let (cv, cp) = (col("vx"), col("p"));
    let n = tyre.nominal();
    let mut out = Vec::new();
    for (i, rec) in rd.records().enumerate() {
        let rec = rec.map_err(|e| GridError::Read {
            path: p.clone(),
            message: e.to_string(),
        })?;
        let cell = |c: usize| -> Result<f64, GridError> {
            let s = rec.get(c).unwrap_or("");
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| GridError::Cell {
                    path: p.clone(),
                    row: i + 1,
                    column: headers.get(c).unwrap_or("").to_string(),
                    value: s.to_string(),
                })
        };
        out.push(OperatingPoint {
            fz: cell(cf)? * n.fz,
            kappa: cell(ck)?,
            alpha: cell(ca)?,
            gamma: cell(cg)?,
            vx: cv.map(cell).transpose()?.unwrap_or(n.vx),
            p: cp.map(cell).transpose()?.unwrap_or(n.p),
        });
    }
    Ok(out)
}

/// The columns of a grid evaluation: the evaluator's outputs (Fx, Fy, Mz, Mx, My
/// first), then the operating point.
pub fn grid_columns() -> Vec<&'static str> {
    let mut c: Vec<&str> = eval_model().output_names.to_vec();
    c.extend(["Fz", "kappa", "alpha", "gamma", "Vx", "P"]);
    c
}

/// Evaluates the tyre at every point: one row of [`grid_columns`] per point.
pub fn eval_grid(tyre: &Tyre, points: &[OperatingPoint]) -> Vec<Vec<f64>> {
    let p = tyre.eval_params(1.0);
    points
        .iter()
        .map(|pt| {
            let mut y = tyre.eval(&p, pt);
            y.extend([pt.fz, pt.kappa, pt.alpha, pt.gamma, pt.vx, pt.p]);
            y
        })
        .collect()
}

/// What `symdyn tyre FILE.tir` prints: model, dimensions, nominal load, valid ranges, the
/// stiffnesses and friction at the nominal point, and the warnings.
pub fn summary(t: &Tyre) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let info = |k: &str| match t.info.get(k) {
        Some(TirValue::Num(v)) => format!("{v}"),
        Some(TirValue::Str(v)) => v.clone(),
        None => "-".into(),
    };
    let range = |lo: &str, hi: &str| format!("[{}, {}]", t.get(lo), t.get(hi));
    let _ = writeln!(
        s,
        "{}: {} (FITTYP {}), measured on the {} side",
        t.path,
        t.model.name(),
        t.get("FITTYP"),
        if t.get("TYRESIDE") < 0.0 {
            "right"
        } else {
            "left"
        }
    );
    let _ = writeln!(
        s,
        "  dimensions: unloaded radius {} m, width {} m, aspect ratio {}, rim radius {} m",
        t.get("UNLOADED_RADIUS"),
        info("WIDTH"),
        info("ASPECT_RATIO"),
        info("RIM_RADIUS")
    );
    let _ = writeln!(
        s,
        "  nominal load FNOMIN {} N, reference speed LONGVL {} m/s, VXLOW {} m/s, pressure {} Pa (nominal {} Pa)",
        t.get("FNOMIN"),
        t.get("LONGVL"),
        t.get("VXLOW"),
        t.get("INFLPRES"),
        t.get("NOMPRES")
    );
    let _ = writeln!(
        s,
        "  valid ranges: Fz {} N, kappa {}, alpha {} rad, gamma {} rad, p {} Pa",
        range("FZMIN", "FZMAX"),
        range("KPUMIN", "KPUMAX"),
        range("ALPMIN", "ALPMAX"),
        range("CAMMIN", "CAMMAX"),
        range("PRESMIN", "PRESMAX")
    );
    let p = t.eval_params(1.0);
    let y = t.eval(&p, &t.nominal());
    let m = eval_model();
    let at = |n: &str| {
        m.output_names
            .iter()
            .position(|o| *o == n)
            .map_or(f64::NAN, |k| y[k])
    };
    let _ = writeln!(
        s,
        "  at FNOMIN: Kya {:.0} N/rad, Kxk {:.0} N, mux {:.4}, muy {:.4}",
        at("Kya"),
        at("Kxk"),
        at("mux"),
        at("muy")
    );
    if t.warnings.is_empty() {
        let _ = writeln!(s, "  warnings: none");
    } else {
        let _ = writeln!(s, "  warnings ({}):", t.warnings.len());
        for w in &t.warnings {
            let _ = writeln!(s, "    {w}");
        }
    }
    s
}

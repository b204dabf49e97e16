//! The Magic Formula of `model-spec/tyres/mf_tyre.model`, read from .tir files, against
//! reference values computed by an independent implementation (MFeval 4.3.1 in Octave;
//! assets/tyres/README.md): forces and moments at 150 operating points per file, the slip
//! stiffnesses against the generated Jacobian, the Jacobian against central differences;
//! and the reader on real, malformed and mutated files.

use std::path::{Path, PathBuf};

use symdyn::tyre::{self, OperatingPoint, TirError, TyreModel};

fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/tyres")
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut rd = csv::Reader::from_path(path).unwrap();
    let h: Vec<String> = rd.headers().unwrap().iter().map(str::to_string).collect();
    let rows = rd
        .records()
        .map(|r| {
            r.unwrap()
                .iter()
                .map(|c| c.parse::<f64>().unwrap())
                .collect()
        })
        .collect();
    (h, rows)
}

const FILES: [(&str, &str, TyreModel); 3] = [
    (
        "mfeval-examples/MagicFormula61_Parameters.tir",
        "MagicFormula61_Parameters.mode111.csv",
        TyreModel::Mf61,
    ),
    (
        "mfeval-examples/MagicFormula52_Parameters.tir",
        "MagicFormula52_Parameters.mode121.csv",
        TyreModel::Mf52,
    ),
    (
        "chrono/pactest.tir",
        "pactest.pac2002.mode121.csv",
        TyreModel::Pac2002,
    ),
];

#[test]
fn forces_and_moments_match_the_reference_values_of_each_file() {
    for (tir, reference, model) in FILES {
        agrees_with_mfeval(tir, model, "grid.csv", reference);
    }
}

/// The four files at γ ∈ {−0.05, −0.03, 0, 0.03}, two speeds (10, 30 m/s) and two
/// pressures (2.0, 2.8 bar) against MFeval 4.3.1 (`tools/mfeval_reference.m`): the car
/// runs negative camber on every left wheel, so a γ-for-|γ| slip in PKY3, QBZ5, QDZ10/11,
/// QSX12 or QSX14 fails here, and the speed and pressure terms are exercised away from
/// LONGVL and NOMPRES.
#[test]
fn forces_and_moments_match_mfeval_at_negative_camber_two_speeds_and_two_pressures() {
    for (tir, reference, model) in [
        (
            "mfeval-examples/MagicFormula61_Parameters.tir",
            "MagicFormula61_Parameters.mode111.camber.csv",
            TyreModel::Mf61,
        ),
        (
            "mfeval-examples/PacejkaBook_Defaults.tir",
            "PacejkaBook_Defaults.mode111.camber.csv",
            TyreModel::Mf61,
        ),
        (
            "mfeval-examples/MagicFormula52_Parameters.tir",
            "MagicFormula52_Parameters.mode121.camber.csv",
            TyreModel::Mf52,
        ),
        (
            "chrono/pactest.tir",
            "pactest.pac2002.mode121.camber.csv",
            TyreModel::Pac2002,
        ),
    ] {
        agrees_with_mfeval(tir, model, "camber_grid.csv", reference);
    }
}

/// symdyn's tyre of `tir` on the points of `grid` against MFeval's `reference` values:
/// forces, moments, friction, stiffnesses, trail and residual torque within 1e-9 of each
/// column's largest |value|, the inputs as given.
fn agrees_with_mfeval(tir: &str, model: TyreModel, grid: &str, reference: &str) {
    let t = tyre::load(&assets().join(tir)).unwrap();
    assert_eq!(t.model, model, "{tir}");
    let points = tyre::read_grid(&assets().join("reference").join(grid), &t).unwrap();
    let got = tyre::eval_grid(&t, &points);
    let cols = tyre::grid_columns();
    let (h, want) = read_csv(&assets().join("reference").join(reference));
    assert_eq!(got.len(), want.len(), "{tir}: one row per grid row");
    let mut worst = (0.0f64, "");
    for name in [
        "Fx", "Fy", "Mz", "Mx", "My", "mux", "muy", "Kya", "Kxk", "t", "Mzr",
    ] {
        let g = cols.iter().position(|c| *c == name).unwrap();
        let w = h.iter().position(|c| c == name).unwrap();
        let scale = want
            .iter()
            .map(|r| r[w].abs())
            .fold(0.0, f64::max)
            .max(1e-300);
        for (k, (gr, wr)) in got.iter().zip(&want).enumerate() {
            let err = (gr[g] - wr[w]).abs() / scale;
            if err > worst.0 {
                worst = (err, name);
            }
            assert!(
                err <= 1e-9,
                "{tir} ({grid}) row {k}: {name} = {} against {} (error {err:.2e} of the column's largest |value|)",
                gr[g],
                wr[w]
            );
        }
    }
    println!(
        "{tir} ({grid}): worst {} at {:.1e} of its largest |value|",
        worst.1, worst.0
    );
    // The grid's inputs went in as given (Fz = fz_rel FNOMIN, Vx and P).
    for (col, tol) in [("Fz", 1e-9), ("Vx", 0.0), ("P", 0.0), ("gamma", 0.0)] {
        let w = h.iter().position(|c| c == col).unwrap();
        let g = cols.iter().position(|c| *c == col).unwrap();
        for (gr, wr) in got.iter().zip(&want) {
            assert!(
                (gr[g] - wr[w]).abs() <= tol * wr[w].abs(),
                "{tir}: {col} {} vs {}",
                gr[g],
                wr[w]
            );
        }
    }
}

fn out(name: &str) -> usize {
    tyre::eval_model()
        .output_names
        .iter()
        .position(|o| *o == name)
        .unwrap()
}

fn input(name: &str) -> usize {
    tyre::eval_model()
        .input_names
        .iter()
        .position(|o| *o == name)
        .unwrap()
}

/// Kya = ∂Fy0/∂α at α_y = 0 and Kxk = ∂Fx0/∂κ at κ_x = 0: the files' columns against the
/// generated output Jacobian at the slip where the shifted slip is zero (pure slip).
#[test]
fn slip_stiffnesses_of_the_files_equal_the_generated_jacobian_at_zero_slip() {
    let n_in = tyre::eval_model().n_inputs();
    for (tir, reference, _) in FILES {
        let t = tyre::load(&assets().join(tir)).unwrap();
        let p = t.eval_params(1.0);
        let (h, want) = read_csv(&assets().join("reference").join(reference));
        let col = |c: &str| h.iter().position(|x| x == c).unwrap();
        let mut checked = 0;
        for r in &want {
            let base = OperatingPoint {
                fz: r[col("Fz")],
                kappa: 0.0,
                alpha: 0.0,
                gamma: r[col("gamma")],
                vx: r[col("Vx")],
                p: r[col("P")],
            };
            let y = t.eval(&p, &base);
            // Cornering: at alpha = -SHy (tan for the book's alpha*), kappa = 0.
            let a0 = if t.model.star() {
                (-y[out("SHy")]).atan()
            } else {
                -y[out("SHy")]
            };
            let pt = OperatingPoint { alpha: a0, ..base };
            let d = t.eval_jacobian(&p, &pt);
            let mut dfy = d[out("Fy") * n_in + input("alpha")];
            if t.model.star() {
                // d/d alpha of tan(alpha): the file's Kya is per unit alpha*.
                dfy *= a0.cos().powi(2);
            }
            let kya = r[col("Kya")];
            assert!(
                (dfy - kya).abs() <= 1e-6 * kya.abs(),
                "{tir}: dFy/dalpha = {dfy} against Kya = {kya}"
            );
            // Braking/driving: at kappa = -SHx, alpha = 0.
            let pt = OperatingPoint {
                kappa: -y[out("SHx")],
                ..base
            };
            let d = t.eval_jacobian(&p, &pt);
            let dfx = d[out("Fx") * n_in + input("kappa")];
            let kxk = r[col("Kxk")];
            assert!(
                (dfx - kxk).abs() <= 1e-6 * kxk.abs(),
                "{tir}: dFx/dkappa = {dfx} against Kxk = {kxk}"
            );
            checked += 1;
        }
        assert_eq!(checked, 150);
    }
}

/// The generated ∂y/∂u against Richardson-extrapolated central differences, at points
/// away from the clamps, the sign switches and the low-speed branch.
#[test]
fn output_jacobian_matches_central_differences_away_from_the_clamps() {
    let m = tyre::eval_model();
    let n_in = m.n_inputs();
    for (tir, _, _) in FILES {
        let t = tyre::load(&assets().join(tir)).unwrap();
        let p = t.eval_params(0.9);
        let n = t.nominal();
        let points = [
            (0.8, 0.03, 0.04, 0.01),
            (1.3, -0.07, -0.06, -0.02),
            (0.5, 0.12, -0.11, 0.03),
            (1.1, -0.02, 0.09, -0.01),
        ];
        for (fz_rel, kappa, alpha, gamma) in points {
            let pt = OperatingPoint {
                fz: fz_rel * n.fz,
                kappa,
                alpha,
                gamma,
                vx: 0.9 * n.vx,
                p: n.p,
            };
            let d = t.eval_jacobian(&p, &pt);
            let u0 = [pt.fz, pt.kappa, pt.alpha, pt.gamma, pt.vx, pt.p];
            for j in 0..n_in {
                let scale = u0[j].abs().max(1e-2);
                let f = |h: f64| {
                    let mut up = u0;
                    let mut dn = u0;
                    up[j] += h;
                    dn[j] -= h;
                    let at = |u: [f64; 6]| {
                        t.eval(
                            &p,
                            &OperatingPoint {
                                fz: u[0],
                                kappa: u[1],
                                alpha: u[2],
                                gamma: u[3],
                                vx: u[4],
                                p: u[5],
                            },
                        )
                    };
                    let (a, b) = (at(up), at(dn));
                    a.iter()
                        .zip(&b)
                        .map(|(x, y)| (x - y) / (2.0 * h))
                        .collect::<Vec<f64>>()
                };
                let h = 1e-4 * scale;
                let (d1, d2) = (f(h), f(h / 2.0));
                for i in 0..5 {
                    let fd = (4.0 * d2[i] - d1[i]) / 3.0;
                    let an = d[i * n_in + j];
                    let tol = 1e-6 * (an.abs().max(fd.abs())) + 1e-7 * (1.0 / scale);
                    assert!(
                        (an - fd).abs() <= tol.max(1e-9),
                        "{tir} at {pt:?}: d{}/d{} = {an}, differences give {fd}",
                        m.output_names[i],
                        m.input_names[j]
                    );
                }
            }
        }
    }
}

#[test]
fn the_unstable_set_is_refused_by_key() {
    let e = tyre::load(&assets().join("mfeval-examples/Model_Unstable.tir")).unwrap_err();
    let s = e.to_string();
    assert!(s.contains("PKY1") && s.contains("line 209"), "{s}");
    // With PKY1 fixed, PDX1 = 0 is what is refused next.
    let text = std::fs::read_to_string(assets().join("mfeval-examples/Model_Unstable.tir"))
        .unwrap()
        .replace(
            "PKY1                     =    32.2737",
            "PKY1                     =    -32.2737",
        );
    let f = tyre::parse(&text, "unstable-fixed.tir").unwrap();
    let e = f.tyre(&tyre::fields()).unwrap_err();
    assert!(e.to_string().contains("PDX1"), "{e}");
}

#[test]
fn the_reader_takes_what_real_files_hold() {
    // CRLF, a table in a section, Fortran numbers, `!` and `$` comments, `MASS` in both
    // [UNITS] and [INERTIA], 'radian' in any case, PAC2002's pressure names.
    let base = std::fs::read_to_string(assets().join("chrono/pactest.tir")).unwrap();
    let text = base
        .replace(
            "FNOMIN                   = 4850",
            "FNOMIN                   = 4.85D+003",
        )
        .replace(
            "ANGLE                    ='radians'",
            "ANGLE                    ='RADIAN'",
        )
        .replace(
            "[VERTICAL]\n",
            "[VERTICAL]\n{pen fz}\n 0.0 0.0\n 0.01 2100\n",
        )
        .replace('\n', "\r\n")
        + "[INERTIA]\r\nMASS = 9.3 $ kg\r\n! a banner\r\n[TIRE_CONDITIONS]\r\nIP = 2.5e+005\r\n";
    let f = tyre::parse(&text, "variant.tir").unwrap();
    assert_eq!(f.get("MASS").map(|e| e.section.as_str()), Some("INERTIA"));
    let t = f.tyre(&tyre::fields()).unwrap();
    assert_eq!(t.get("FNOMIN"), 4850.0);
    assert_eq!(t.get("INFLPRES"), 250_000.0);
    assert_eq!(
        t.get("NOMPRES"),
        250_000.0,
        "an absent nominal pressure is the inflation pressure"
    );
    assert_eq!(t.model, TyreModel::Pac2002);
    assert_eq!(t.get("FITTYP"), 6.0);
}

#[test]
fn absent_keys_follow_the_policy_with_one_warning_each() {
    let base =
        std::fs::read_to_string(assets().join("mfeval-examples/PacejkaBook_Defaults.tir")).unwrap();
    let text: String = base
        .lines()
        .filter(|l| {
            !l.starts_with("LMUY ")
                && !l.starts_with("PKY4 ")
                && !l.starts_with("QSX1 ")
                && !l.starts_with("TYRESIDE")
        })
        .map(|l| format!("{l}\n"))
        .collect();
    let t = tyre::parse(&text, "absent.tir")
        .unwrap()
        .tyre(&tyre::fields())
        .unwrap();
    assert_eq!(t.get("LMUY"), 1.0);
    assert_eq!(t.get("PKY4"), 2.0);
    assert_eq!(t.get("QSX1"), 0.0);
    assert_eq!(t.get("TYRESIDE"), 1.0);
    assert_eq!(t.warnings.len(), 4, "{:?}", t.warnings);
    for k in ["LMUY", "PKY4", "QSX1", "TYRESIDE"] {
        assert!(
            t.warnings.iter().any(|w| w.starts_with(k)),
            "{k}: {:?}",
            t.warnings
        );
    }
    // The nominal load cannot be made up.
    let text: String = base
        .lines()
        .filter(|l| !l.starts_with("FNOMIN"))
        .map(|l| format!("{l}\n"))
        .collect();
    let e = tyre::parse(&text, "x.tir")
        .unwrap()
        .tyre(&tyre::fields())
        .unwrap_err();
    assert!(e.to_string().contains("FNOMIN"), "{e}");
}

#[test]
fn malformed_files_are_located_errors_naming_the_key() {
    let base =
        std::fs::read_to_string(assets().join("mfeval-examples/PacejkaBook_Defaults.tir")).unwrap();
    let line_of = |needle: &str| base.lines().position(|l| l.starts_with(needle)).unwrap() + 1;
    let cases: Vec<(String, String)> = vec![
        (
            base.replace(
                "PDX1                     =    1 ",
                "PDX1                     =    1.0.0 ",
            ),
            format!("absent.tir:{}: PDX1", line_of("PDX1")),
        ),
        (
            base.replace(
                "PCY1                     =    1.3",
                "PCY1                     =    ",
            ),
            format!(":{}: PCY1: no value", line_of("PCY1")),
        ),
        (
            base.replace(
                "TYRESIDE                 =    'Left'",
                "TYRESIDE                 =    'Left",
            ),
            format!(":{}: TYRESIDE: unterminated", line_of("TYRESIDE")),
        ),
        (
            base.replace(
                "ANGLE                    =    'radians'",
                "ANGLE                    =    'deg'",
            ),
            "ANGLE = 'deg'".to_string(),
        ),
        (
            base.replace(
                "FITTYP                   =    61",
                "FITTYP                   =    7",
            ),
            "FITTYP = 7".to_string(),
        ),
        (
            base.replace("[MODEL]", "[MODEL"),
            ":13: section header".to_string(),
        ),
        (
            base.replace(
                "[LONGITUDINAL_COEFFICIENTS]\n",
                "[LONGITUDINAL_COEFFICIENTS]\nPCX1 = 1.7\n",
            ),
            "PCX1: given twice".to_string(),
        ),
        (
            base.clone() + "PCX1 = 1.7\n",
            "PCX1 is given in".to_string(),
        ),
        (
            base.replace("PCX1                     =    1.6", "PCX1 1.6"),
            "expected `KEY = value`".to_string(),
        ),
        (
            base.replace(
                "PKX1                     =    16",
                "PKX1                     =    -16",
            ),
            "PKX1".to_string(),
        ),
        (
            base.replace(
                "FZMAX                    =    10000",
                "FZMAX                    =    50",
            ),
            "FZMIN".to_string(),
        ),
    ];
    for (text, want) in cases {
        let r = tyre::parse(&text, "absent.tir").and_then(|f| f.tyre(&tyre::fields()));
        let e = r.expect_err(&want);
        assert!(e.to_string().contains(&want), "{e} should contain {want}");
    }
    match tyre::load(Path::new("no/such.tir")) {
        Err(TirError::Read { path, .. }) => assert_eq!(path, "no/such.tir"),
        other => panic!("{other:?}"),
    }
}

/// A small deterministic generator (no dependency needed for a fixed-seed mutation run).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// 2,400 mutated files (keys, values, sections, encodings, truncation): each is an error
/// or a tyre whose forces are finite, never a panic; every run of the reader is bounded
/// (a line-by-line parser with no backtracking).
#[test]
fn mutated_files_give_errors_or_warnings_never_a_panic() {
    let sources: Vec<String> = [
        "mfeval-examples/MagicFormula61_Parameters.tir",
        "mfeval-examples/MagicFormula52_Parameters.tir",
        "mfeval-examples/PacejkaBook_Defaults.tir",
        "chrono/pactest.tir",
    ]
    .iter()
    .map(|f| std::fs::read_to_string(assets().join(f)).unwrap())
    .collect();
    let fields = tyre::fields();
    let junk = [
        "1e+999", "nan", "'x'", "", "=", "[", "]", "{a b}", "-0.0", "1e-320", "$", "!", "\u{feff}",
        "é", "\0", "1D400", "0x10", "inf", "''", "-",
    ];
    let mut rng = Lcg(0x5eed_2026);
    let (mut ok, mut errors) = (0, 0);
    for k in 0..2400 {
        let src = &sources[k % sources.len()];
        let mut lines: Vec<String> = src.lines().map(str::to_string).collect();
        for _ in 0..1 + rng.below(4) {
            if lines.is_empty() {
                lines.push(String::new());
            }
            let i = rng.below(lines.len());
            match rng.below(9) {
                0 => {
                    lines.remove(i);
                }
                1 => {
                    lines[i] = format!(
                        "{} = {}",
                        lines[i].split('=').next().unwrap_or("").trim(),
                        junk[rng.below(junk.len())]
                    )
                }
                2 => lines.insert(i, junk[rng.below(junk.len())].to_string()),
                3 => {
                    let j = rng.below(lines.len());
                    lines.swap(i, j);
                }
                4 => lines.truncate(i),
                5 => {
                    let l = &lines[i];
                    let cut = l
                        .char_indices()
                        .map(|(c, _)| c)
                        .nth(rng.below(l.chars().count() + 1))
                        .unwrap_or(l.len());
                    lines[i] = l[..cut].to_string();
                }
                6 => lines[i] = lines[i].to_lowercase(),
                7 => {
                    // A value scaled by a factor: physically odd sets.
                    if let Some((key, rest)) = lines[i].split_once('=') {
                        let v = rest.split('$').next().unwrap_or("").trim();
                        if let Ok(x) = v.parse::<f64>() {
                            let f = [-1.0, 0.0, 1e6, -1e-6, 3.0][rng.below(5)];
                            lines[i] = format!("{key}= {}", x * f);
                        }
                    }
                }
                _ => lines.insert(i, "[NEW_SECTION]".to_string()),
            }
        }
        let sep = if rng.below(2) == 0 { "\n" } else { "\r\n" };
        let text = lines.join(sep);
        let bytes: Vec<u8> = if rng.below(10) == 0 {
            // Latin-1 bytes in a comment.
            let mut b = text.into_bytes();
            b.extend_from_slice(b"\n$ \xe9\xff\n");
            b
        } else {
            text.into_bytes()
        };
        // Removed when the test ends, passed or not.
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().to_path_buf();
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(format!("m{k}.tir"));
        std::fs::write(&path, &bytes).unwrap();
        match tyre::read(&path)
            .and_then(|f| f.tyre(&fields))
            .and_then(|t| t.check_finite().map(|()| t))
        {
            Ok(t) => {
                ok += 1;
                let y = t.eval(&t.eval_params(1.0), &t.nominal());
                assert!(y[..5].iter().all(|v| v.is_finite()), "mutation {k}: {y:?}");
            }
            Err(e) => {
                errors += 1;
                assert!(!e.to_string().is_empty());
            }
        }
        let _ = std::fs::remove_file(&path);
    }
    assert!(
        ok > 100 && errors > 100,
        "both outcomes occur: {ok} usable, {errors} refused"
    );
}

fn file_text(name: &str) -> String {
    std::fs::read_to_string(assets().join(name)).unwrap()
}

fn lines_without(text: &str, drop: impl Fn(&str) -> bool) -> String {
    text.lines()
        .filter(|l| !drop(l))
        .map(|l| format!("{l}\n"))
        .collect()
}

/// LGAX, LGAY, LGAZ ≠ 1 would be read and dropped: refused by key and line (LGAY = 0 gave
/// a grid byte-identical to LGAY = 1).
#[test]
fn camber_scales_other_than_one_are_refused_by_key() {
    let base = file_text("mfeval-examples/MagicFormula52_Parameters.tir");
    let line_of = |k: &str| base.lines().position(|l| l.starts_with(k)).unwrap() + 1;
    for k in ["LGAX", "LGAY", "LGAZ"] {
        let text = base.replace(
            &format!("{k}                     = 1 "),
            &format!("{k}                     = 0 "),
        );
        assert_ne!(text, base);
        let e = tyre::parse(&text, "s.tir")
            .unwrap()
            .tyre(&tyre::fields())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(&format!("s.tir:{}: {k} = 0", line_of(k))) && e.contains("camber scale"),
            "{e}"
        );
    }
    // = 1, as in the file, is the neutral value.
    tyre::parse(&base, "s.tir")
        .unwrap()
        .tyre(&tyre::fields())
        .unwrap();
}

/// A key that is neither a coefficient nor an informative key is warned about with the
/// closest known one; the shipped files have none.
#[test]
fn unknown_keys_are_warned_about_with_the_closest_known_key() {
    let base = file_text("mfeval-examples/MagicFormula61_Parameters.tir");
    let line = base.lines().position(|l| l.starts_with("QSY1 ")).unwrap() + 1;
    let t = tyre::parse(&base.replace("\nQSY1 ", "\nQSY01 "), "m.tir")
        .unwrap()
        .tyre(&tyre::fields())
        .unwrap();
    assert!(
        t.warnings.iter().any(
            |w| w == &format!("QSY01: unknown key, did you mean QSY1? (line {line}, not used)")
        ),
        "{:?}",
        t.warnings
    );
    let t = tyre::parse(&(base.clone() + "[EXTRA]\nBANANA = 3\n"), "m.tir")
        .unwrap()
        .tyre(&tyre::fields())
        .unwrap();
    assert!(
        t.warnings
            .iter()
            .any(|w| w.starts_with("BANANA: unknown key (line")),
        "{:?}",
        t.warnings
    );
    for f in [
        "mfeval-examples/MagicFormula61_Parameters.tir",
        "mfeval-examples/MagicFormula52_Parameters.tir",
        "mfeval-examples/PacejkaBook_Defaults.tir",
        "chrono/pactest.tir",
    ] {
        let t = tyre::load(&assets().join(f)).unwrap();
        assert!(
            !t.warnings.iter().any(|w| w.contains("unknown key")),
            "{f}: {:?}",
            t.warnings
        );
    }
}

/// An MF 6.x key in an MF 5.2 file is not silently taken or dropped: a value other than
/// its neutral one is reported with what the 5.2 equations do with it.
#[test]
fn mf6_keys_in_an_mf52_file_are_reported() {
    let base = file_text("mfeval-examples/MagicFormula52_Parameters.tir");
    let text = base.replace(
        "[ALIGNING_COEFFICIENTS]\n",
        "[ALIGNING_COEFFICIENTS]\nQDZ10 = 0.2\n",
    ) + "[ROLLING_COEFFICIENTS]\nQSY7 = 0.85\n";
    assert_ne!(text.len(), base.len() + 30);
    let t = tyre::parse(&text, "m.tir")
        .unwrap()
        .tyre(&tyre::fields())
        .unwrap();
    let has = |s: &str| t.warnings.iter().any(|w| w.contains(s));
    assert!(has("QDZ10 = 0.2 (line"), "{:?}", t.warnings);
    assert!(
        has("QSY7 = 0.85 (line") && has("does not use it"),
        "{:?}",
        t.warnings
    );
}

/// A UTF-8 byte-order mark (Windows editors write one) is accepted, in text and in a file.
#[test]
fn a_leading_byte_order_mark_is_accepted() {
    let base = file_text("mfeval-examples/PacejkaBook_Defaults.tir");
    let plain = tyre::parse(&base, "b.tir")
        .unwrap()
        .tyre(&tyre::fields())
        .unwrap();
    let t = tyre::parse(&format!("\u{feff}{base}"), "b.tir")
        .unwrap()
        .tyre(&tyre::fields())
        .unwrap();
    assert_eq!(t.coefficients, plain.coefficients);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bom.tir");
    let mut bytes = vec![0xEF, 0xBB, 0xBF];
    bytes.extend_from_slice(base.as_bytes());
    std::fs::write(&p, bytes).unwrap();
    assert_eq!(tyre::load(&p).unwrap().coefficients, plain.coefficients);
}

/// A tyre that can give no force is refused: FZMAX = 0, an empty slip range, or a range
/// that misses zero slip.
#[test]
fn a_tyre_that_can_give_no_force_is_refused() {
    let base = file_text("mfeval-examples/PacejkaBook_Defaults.tir");
    let set = |k: &str, v: &str| {
        lines_without(&base, |l| l.starts_with(&format!("{k} "))) + &format!("[X]\n{k} = {v}\n")
    };
    for (k, v, want) in [
        ("FZMAX", "0", "FZMAX"),
        ("ALPMAX", "-1.5", "slip-angle range"),
        ("KPUMIN", "0.1", "contain zero slip"),
    ] {
        let e = tyre::parse(&set(k, v), "z.tir")
            .and_then(|f| f.tyre(&tyre::fields()))
            .unwrap_err()
            .to_string();
        assert!(e.contains(want), "{k} = {v}: {e}");
    }
}

/// One pressure given: the warning states the value the equations use.
#[test]
fn the_pressure_warning_states_the_value_used() {
    let base = file_text("mfeval-examples/MagicFormula61_Parameters.tir");
    let t = tyre::parse(
        &lines_without(&base, |l| l.starts_with("NOMPRES ")),
        "p.tir",
    )
    .unwrap()
    .tyre(&tyre::fields())
    .unwrap();
    assert_eq!(t.get("NOMPRES"), 260_000.0);
    assert!(
        t.warnings
            .iter()
            .any(|w| w == "NOMPRES is absent: taken as INFLPRES = 260000 Pa (dpi = 0)"),
        "{:?}",
        t.warnings
    );
    assert!(
        !t.warnings.iter().any(|w| w.contains("220000")),
        "{:?}",
        t.warnings
    );
}

/// A file without a combined-slip block (Chrono's Sedan_Pac02Tire.tir is one) takes
/// MFeval 4.3.1's defaults, as MFeval does, said in one line: without them Gxa = Gyk = 1
/// and both forces would peak together.
#[test]
fn absent_combined_slip_keys_take_mfevals_defaults_in_one_warning() {
    let base = file_text("mfeval-examples/PacejkaBook_Defaults.tir");
    let combined = |l: &str| {
        [
            "RBX", "RCX", "REX", "RHX", "RBY", "RCY", "REY", "RHY", "RVY", "QSY",
        ]
        .iter()
        .any(|p| l.starts_with(p))
    };
    let text = lines_without(&base, combined);
    let t = tyre::parse(&text, "c.tir")
        .unwrap()
        .tyre(&tyre::fields())
        .unwrap();
    for (k, v) in [
        ("RBX1", 20.0),
        ("RBX2", 15.0),
        ("RCX1", 1.0),
        ("RBY1", 10.0),
        ("RBY2", 10.0),
        ("RCY1", 1.0),
        ("RVY4", 20.0),
        ("RVY5", 2.0),
        ("RVY6", 10.0),
        ("QSY1", 0.01),
        ("QSY3", 4e-4),
        ("QSY4", 4e-5),
        ("RHX1", 0.0),
    ] {
        assert_eq!(t.get(k), v, "{k}");
    }
    let lines: Vec<&String> = t
        .warnings
        .iter()
        .filter(|w| w.contains("MFeval 4.3.1's defaults"))
        .collect();
    assert_eq!(lines.len(), 1, "{:?}", t.warnings);
    assert!(
        !t.warnings.iter().any(|w| w.starts_with("RBX1")),
        "{:?}",
        t.warnings
    );
    // The combined force is reduced: at kappa = 0.028, alpha = -0.243 (the case of the
    // review) Fx is well below its pure-slip value.
    let at = |alpha: f64| {
        let mut p = t.nominal();
        p.kappa = 0.028;
        p.alpha = alpha;
        t.eval(&t.eval_params(1.0), &p)[0]
    };
    assert!(at(-0.243) < 0.5 * at(0.0), "{} vs {}", at(-0.243), at(0.0));
}

//! The vehicle and tyre specs are fully unit-annotated (codegen checks what is annotated,
//! so an unannotated declaration would silently escape the check).

use symdyn::models::MODELS;

#[test]
fn every_vehicle_and_tyre_declaration_has_a_unit() {
    let mut checked = 0;
    for m in MODELS
        .iter()
        .filter(|m| m.spec.starts_with("vehicle/") || m.spec.starts_with("tyres/"))
    {
        let groups = [
            ("state", m.state_names, m.state_units),
            ("input", m.input_names, m.input_units),
            ("param", m.param_names, m.param_units),
            ("output", m.output_names, m.output_units),
        ];
        for (kind, names, units) in groups {
            for (n, u) in names.iter().zip(units) {
                assert!(!u.is_empty(), "{}: {kind} `{n}` has no unit", m.name);
            }
        }
        checked += 1;
    }
    // 6 vehicle14 variants (two on .tir tyres), ride7, handling7, 4 tyre curves, the .tir
    // tyre's evaluator.
    assert_eq!(checked, 13);
}

#[test]
fn units_in_the_registry_are_the_annotations() {
    let m = MODELS
        .iter()
        .find(|m| m.name == "vehicle14_magic_formula")
        .expect("registered");
    let unit = |names: &[&str], units: &[&'static str], n: &str| {
        units[names.iter().position(|x| *x == n).expect(n)]
    };
    assert_eq!(unit(m.state_names, m.state_units, "v_x"), "m/s");
    assert_eq!(unit(m.param_names, m.param_units, "m_s"), "kg");
    assert_eq!(unit(m.output_names, m.output_units, "a_y"), "m/s^2");
}

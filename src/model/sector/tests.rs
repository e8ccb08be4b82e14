use super::*;
use crate::spec;
use std::path::Path;

const QUAD: &str = include_str!("../../../specs/quad.toml");

fn quad_models(src: &str) -> Vec<TsModel> {
    let s = spec::parse(Path::new("quad.toml"), src).unwrap();
    s.subsystems.iter().map(|sub| build(sub, &s.file).unwrap()).collect()
}

#[test]
fn quad_attitude_vertices_match_hand_computation() {
    let att = &quad_models(QUAD)[0];
    assert_eq!(att.rules.len(), 8);
    // Table 3 values, computed here independently of the spec's parameter expressions.
    let (ixx, iyy, izz, jr, l) = (3.82e-3, 3.82e-3, 7.65e-3, 3.357e-5, 0.255);
    let a1 = (iyy - izz) / ixx;
    let a2 = jr / ixx;
    let a3 = (izz - ixx) / iyy;
    let a4 = jr / iyy;
    let e1 = 5.567e-4 / ixx;
    let e3 = 6.354e-4 / izz;
    // rule 1: all premises at their upper bound; rule 2: Omega_r lower; rule 3: dpsi lower
    let expect = [
        (1, 0.5, 0.5, 4.0),
        (2, 0.5, 0.5, -4.0),
        (3, 0.5, -0.5, 4.0),
        (5, -0.5, 0.5, 4.0),
        (8, -0.5, -0.5, -4.0),
    ];
    for (rule, dtheta, dpsi, om) in expect {
        let r = &att.rules[rule - 1];
        assert_eq!(r.index, rule);
        let corner: Vec<f64> = r.corner.iter().map(|c| c.value).collect();
        assert_eq!(corner, vec![dtheta, dpsi, om], "rule {rule} corner");
        assert!(
            (r.a[(1, 3)] - (a1 * dpsi - a2 * om)).abs() < 1e-15,
            "rule {rule} A(2,4)"
        );
        assert!(
            (r.a[(3, 1)] - (a3 * dpsi + a4 * om)).abs() < 1e-15,
            "rule {rule} A(4,2)"
        );
        assert_eq!(r.a[(5, 1)], 0.0, "a5 = 0");
        assert!((r.a[(1, 1)] + e1).abs() < 1e-15 && (r.a[(5, 5)] + e3).abs() < 1e-15);
        assert_eq!(r.a[(0, 1)], 1.0);
        assert!((r.b[(1, 0)] - l / ixx).abs() < 1e-12 && (r.b[(5, 2)] - 1.0 / izz).abs() < 1e-12);
    }
    assert_eq!(att.rules[0].corner[0].side, CornerSide::Hi);
    assert_eq!(att.rules[1].corner[2].side, CornerSide::Lo);
    assert!(att.exactness.max_rel_error < 1e-14);
}

#[test]
fn a5_zero_makes_dtheta_redundant_and_not_otherwise() {
    let models = quad_models(QUAD);
    assert_eq!(models[0].redundant_premises, vec!["dtheta".to_string()]);
    assert!(models[1].redundant_premises.is_empty());
    assert!(models[0].common_b());
    assert!(!models[1].common_b());
    // dtheta is the first premise (slowest): rules 5..8 repeat rules 1..4.
    assert_eq!(models[0].first_twin(), [0, 1, 2, 3, 0, 1, 2, 3]);
    assert_eq!(models[1].first_twin(), [0, 1]);
    // an airframe with Ixx != Iyy: a5 != 0, dtheta matters
    let asym = QUAD.replacen("Iyy = 3.82e-3", "Iyy = 4.1e-3", 1);
    let models = quad_models(&asym);
    assert!(
        models[0].redundant_premises.is_empty(),
        "{:?}",
        models[0].redundant_premises
    );
    assert_eq!(models[0].first_twin(), (0..8).collect::<Vec<_>>());
}

#[test]
fn altitude_vertices_and_integral_augmentation() {
    let alt = &quad_models(QUAD)[1];
    let m = 0.486;
    assert_eq!(alt.states, vec!["z", "dz", "int_z"]);
    assert_eq!(alt.rules.len(), 2);
    let d2 = (std::f64::consts::PI / 3.0).cos().powi(2);
    assert!((alt.premises[0].lo - d2).abs() < 1e-15 && alt.premises[0].hi == 1.0);
    assert!((alt.rules[0].b[(1, 0)] + 1.0 / m).abs() < 1e-14);
    assert!((alt.rules[1].b[(1, 0)] + d2 / m).abs() < 1e-14);
    assert_eq!(alt.rules[0].b[(2, 0)], 0.0);
    // xi' = z: row 3 of A~ selects z
    let a = &alt.rules[0].a;
    assert_eq!((a[(2, 0)], a[(2, 1)], a[(2, 2)]), (1.0, 0.0, 0.0));
    assert!((a[(1, 1)] + 0.048 / m).abs() < 1e-15);
    assert_eq!(alt.rules[0].c.as_ref().unwrap(), &vec![0.0, 9.81, 0.0]);
}

#[test]
fn memberships_are_a_partition_of_unity_and_clamp() {
    let p = vec![
        PremiseBounds {
            name: "a".into(),
            expr: "a".into(),
            lo: -1.0,
            hi: 1.0,
        },
        PremiseBounds {
            name: "b".into(),
            expr: "b".into(),
            lo: 0.0,
            hi: 4.0,
        },
    ];
    let h = memberships(&p, &[0.5, 1.0]);
    assert_eq!(h.len(), 4);
    assert!((h.iter().sum::<f64>() - 1.0).abs() < 1e-15);
    // rule 1 = (a hi, b hi): w_a^hi = 0.75, w_b^hi = 0.25
    assert!((h[0] - 0.75 * 0.25).abs() < 1e-15 && (h[3] - 0.25 * 0.75).abs() < 1e-15);
    // outside the box the premise is clamped: a = 7 behaves like a = 1
    let h = memberships(&p, &[7.0, -3.0]);
    assert_eq!(h, vec![0.0, 1.0, 0.0, 0.0]);
}

#[test]
fn non_multi_affine_entry_is_named() {
    let src = QUAD.replacen("\"a5*dtheta\"", "\"a5*dtheta + Omega_r^2\"", 1);
    let s = spec::parse(Path::new("quad.toml"), &src).unwrap();
    let e = build(&s.subsystems[0], &s.file).unwrap_err().to_string();
    assert!(
        e.contains("A (row 6, column 2)") && e.contains("not multi-affine"),
        "{e}"
    );
    // products of different premises are multi-affine and pass
    let src = QUAD.replacen("\"a5*dtheta\"", "\"a5*dtheta + 0.01*dpsi*Omega_r\"", 1);
    let s = spec::parse(Path::new("quad.toml"), &src).unwrap();
    assert!(build(&s.subsystems[0], &s.file).is_ok());
}

use super::*;
use crate::spec::{Decay, Discretization, Relaxation};

/// A minimal valid spec: a pendulum-like 2-state system with one premise.
const BASE: &str = r#"
[parameters]
k = 2.0
k2 = "k * 3"

[signals]
states = ["x1", "x2"]
inputs = ["u"]

[subsystems.plant]
states = ["x1", "x2"]
inputs = ["u"]
premises = [{ name = "z", expr = "sin(x1)", bounds = [-1, 1] }]
A = [[0, 1], ["k2*z", -1]]
B = [[0], [1]]

[designs.tw]
subsystem = "plant"
theorem = "tanaka-wang"
"#;

fn parse_str(src: &str) -> Result<Spec> {
    parse(Path::new("test.toml"), src)
}

/// Replaces `from` (which must occur) in BASE and returns the error text.
fn error_after(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "test bug: '{from}' not in BASE");
    let src = BASE.replacen(from, to, 1);
    match parse_str(&src) {
        Ok(_) => panic!("expected an error after replacing '{from}' with '{to}'"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn base_spec_parses_with_resolved_parameters() {
    let s = parse_str(BASE).unwrap();
    assert_eq!(s.parameters["k2"], 6.0);
    assert_eq!(s.subsystems[0].premises[0].name, "z");
    assert_eq!(
        s.designs[0].theorem,
        TheoremSpec::TanakaWang {
            relaxation: Relaxation::TanakaWang,
            alpha: 0.0,
            constraints: Default::default(),
        }
    );
    assert_eq!(s.name, "test");
}

#[test]
fn toml_syntax_errors_carry_line_and_column() {
    let e = parse_str("[signals\nstates = 1").unwrap_err().to_string();
    assert!(e.starts_with("test.toml:"), "{e}");
    assert!(e.contains("line 1"), "{e}");
}

#[test]
fn unknown_keys_are_rejected_by_name() {
    let e = error_after("inputs = [\"u\"]\npremises", "inputs = [\"u\"]\nfoo = 1\npremises");
    assert!(e.contains("unknown field `foo`"), "{e}");
    let e = error_after("theorem = \"tanaka-wang\"", "theorem = \"tanaka-wang\"\nradius = 3");
    assert!(e.contains("designs.tw.radius") && e.contains("not a setting"), "{e}");
}

#[test]
fn missing_required_field() {
    let e = error_after("B = [[0], [1]]", "");
    assert!(e.contains("missing field `B`"), "{e}");
}

#[test]
fn non_finite_numbers() {
    let e = error_after("k = 2.0", "k = nan");
    assert!(e.contains("parameters.k") && e.contains("not a finite number"), "{e}");
    let e = error_after("A = [[0, 1]", "A = [[0, inf]");
    assert!(e.contains("A (row 1, column 2)") && e.contains("finite"), "{e}");
    let e = error_after("k2 = \"k * 3\"", "k2 = \"k / 0\"");
    assert!(e.contains("parameters.k2") && e.contains("inf"), "{e}");
}

#[test]
fn unknown_names_in_expressions() {
    let e = error_after("\"k2*z\"", "\"k2*q\"");
    assert!(
        e.contains("subsystems.plant.A (row 2, column 1)") && e.contains("unknown name 'q'"),
        "{e}"
    );
    // a state used directly in an entry must be declared as a premise
    let e = error_after("\"k2*z\"", "\"k2*x1\"");
    assert!(e.contains("'x1' is a signal but not a premise"), "{e}");
    let e = error_after("expr = \"sin(x1)\"", "expr = \"sin(y)\"");
    assert!(e.contains("premises[0].expr") && e.contains("unknown name 'y'"), "{e}");
    let e = error_after("k2 = \"k * 3\"", "k2 = \"kk * 3\"");
    assert!(e.contains("parameters.k2") && e.contains("unknown name 'kk'"), "{e}");
}

#[test]
fn errors_point_at_line_and_column() {
    let e = error_after("\"k2*z\"", "\"k2*q\"");
    // "test.toml:LINE:COL: key: message"
    let loc: Vec<&str> = e.splitn(4, ':').collect();
    let line: usize = loc[1].parse().expect("line number");
    let col: usize = loc[2].parse().expect("column number");
    let src_line = BASE
        .replacen("\"k2*z\"", "\"k2*q\"", 1)
        .lines()
        .nth(line - 1)
        .unwrap()
        .to_string();
    assert!(src_line[col - 1..].starts_with("\"k2*q\""), "{e} → {src_line}");
}

#[test]
fn dimension_errors() {
    let e = error_after("A = [[0, 1], [\"k2*z\", -1]]", "A = [[0, 1, 0], [\"k2*z\", -1, 0]]");
    assert!(
        e.contains("subsystems.plant.A") && e.contains("expected 2") && e.contains("square"),
        "{e}"
    );
    let e = error_after("B = [[0], [1]]", "B = [[0], [1], [2]]");
    assert!(e.contains("subsystems.plant.B") && e.contains("expected 2 rows"), "{e}");
    let e = error_after("B = [[0], [1]]", "B = [[0, 1], [1, 0]]");
    assert!(e.contains("subsystems.plant.B") && e.contains("one per input"), "{e}");
}

#[test]
fn bounds_must_be_ordered_pairs() {
    let e = error_after("bounds = [-1, 1]", "bounds = [1, 1]");
    assert!(e.contains("premises[0].bounds") && e.contains("lo < hi"), "{e}");
    let e = error_after("bounds = [-1, 1]", "bounds = [2, -1]");
    assert!(e.contains("lo < hi"), "{e}");
    let e = error_after("bounds = [-1, 1]", "bounds = [-1]");
    assert!(e.contains("expected [lo, hi]"), "{e}");
    // bounds may be parameter expressions
    let ok = parse_str(&BASE.replacen("bounds = [-1, 1]", "bounds = [\"-k\", \"k^2\"]", 1)).unwrap();
    let p = &ok.subsystems[0].premises[0];
    assert_eq!((p.lo, p.hi), (-2.0, 4.0));
}

#[test]
fn cyclic_parameters_are_named() {
    let e = error_after("k = 2.0", "k = \"k2 + 1\"");
    assert!(
        e.contains("cyclic parameter definitions") && (e.contains("k -> k2 -> k") || e.contains("k2 -> k -> k2")),
        "{e}"
    );
}

#[test]
fn unknown_references() {
    let e = error_after("subsystem = \"plant\"", "subsystem = \"plnt\"");
    assert!(
        e.contains("designs.tw.subsystem") && e.contains("unknown subsystem 'plnt'"),
        "{e}"
    );
    let e = error_after("theorem = \"tanaka-wang\"", "theorem = \"tanaka\"");
    assert!(e.contains("unknown theorem 'tanaka'") && e.contains("d-region"), "{e}");
    let e = error_after(
        "states = [\"x1\", \"x2\"]\ninputs = [\"u\"]\npremises",
        "states = [\"x1\", \"x3\"]\ninputs = [\"u\"]\npremises",
    );
    assert!(
        e.contains("subsystems.plant.states[1]") && e.contains("unknown state 'x3'"),
        "{e}"
    );
}

#[test]
fn d_region_settings_are_checked() {
    let dr = "theorem = \"d-region\"\ncenter = -3\nradius = 2";
    assert!(parse_str(&BASE.replacen("theorem = \"tanaka-wang\"", dr, 1)).is_ok());
    let e = error_after("theorem = \"tanaka-wang\"", "theorem = \"d-region\"\ncenter = -3");
    assert!(e.contains("designs.tw.radius") && e.contains("needs 'radius'"), "{e}");
    let e = error_after(
        "theorem = \"tanaka-wang\"",
        "theorem = \"d-region\"\ncenter = 3\nradius = 1",
    );
    assert!(e.contains("designs.tw.center") && e.contains("negative"), "{e}");
    let e = error_after(
        "theorem = \"tanaka-wang\"",
        "theorem = \"d-region\"\ncenter = -3\nradius = 0",
    );
    assert!(e.contains("designs.tw.radius") && e.contains("positive"), "{e}");
}

#[test]
fn names_are_checked() {
    let e = error_after("k = 2.0", "E = 2.0");
    assert!(e.contains("reserved"), "{e}");
    let e = error_after(
        "states = [\"x1\", \"x2\"]\ninputs = [\"u\"]\n\n",
        "states = [\"x1\", \"x1\"]\ninputs = [\"u\"]\n\n",
    );
    assert!(e.contains("already defined"), "{e}");
    let e = error_after("name = \"z\"", "name = \"k\"");
    assert!(e.contains("already a parameter"), "{e}");
}

const HEAD: &str = "states = [\"x1\", \"x2\"]\ninputs = [\"u\"]\npremises";

#[test]
fn discrete_time_settings_are_checked() {
    let with = |extra: &str| format!("{extra}\n{HEAD}");
    let e = error_after(HEAD, &with("time = \"discrete\""));
    assert!(
        e.contains("subsystems.plant.period") && e.contains("needs period"),
        "{e}"
    );
    let e = error_after(HEAD, &with("period = 0.1"));
    assert!(
        e.contains("subsystems.plant.period") && e.contains("only applies"),
        "{e}"
    );
    let e = error_after(HEAD, &with("time = \"discrete\"\nperiod = -1"));
    assert!(e.contains("must be positive"), "{e}");
    let e = error_after(
        HEAD,
        &with("time = \"discrete\"\nperiod = 0.1\ndiscretization = \"tustin\""),
    );
    assert!(e.contains("unknown discretization 'tustin'"), "{e}");
    // a continuous-time theorem on a discrete subsystem is refused
    let e = error_after(
        HEAD,
        &with("time = \"discrete\"\nperiod = 0.1\ndiscretization = \"zoh\""),
    );
    assert!(
        e.contains("designs.tw.theorem") && e.contains("continuous-time condition"),
        "{e}"
    );
    // and the other way round
    let e = error_after("theorem = \"tanaka-wang\"", "theorem = \"klug-pdlf\"");
    assert!(e.contains("discrete-time condition"), "{e}");
    let ok = BASE
        .replacen(
            HEAD,
            &with("time = \"discrete\"\nperiod = \"k/20\"\ndiscretization = \"euler\""),
            1,
        )
        .replacen("theorem = \"tanaka-wang\"", "theorem = \"klug-pdlf\"\nalpha = 2", 1);
    let s = parse_str(&ok).unwrap();
    assert_eq!(
        s.subsystems[0].time,
        TimeDomain::Discrete {
            period: 0.1,
            method: Some(Discretization::Euler)
        }
    );
    assert!(matches!(
        s.designs[0].theorem,
        TheoremSpec::KlugPdlf {
            decay: Decay::Alpha(2.0),
            common_q: false,
            ..
        }
    ));
    let both = ok.replacen("alpha = 2", "alpha = 2\nlambda = 0.5", 1);
    assert!(parse_str(&both).unwrap_err().to_string().contains("give one of"));
    let bad_l = ok.replacen("alpha = 2", "lambda = 1.5", 1);
    assert!(parse_str(&bad_l).unwrap_err().to_string().contains("(0, 1]"));
    let foreign = ok.replacen("alpha = 2", "alpha = 2\nradius = 3", 1);
    assert!(
        parse_str(&foreign)
            .unwrap_err()
            .to_string()
            .contains("designs.tw.radius: not a setting of theorem 'klug-pdlf'")
    );
}

#[test]
fn mpc_settings_are_checked() {
    let disc = BASE.replacen(
        HEAD,
        &format!("time = \"discrete\"\nperiod = 0.1\ndiscretization = \"zoh\"\n{HEAD}"),
        1,
    );
    let mpc = |settings: &str| {
        disc.replacen(
            "theorem = \"tanaka-wang\"",
            &format!("theorem = \"feng-mpc\"\n{settings}"),
            1,
        )
    };
    let good = "x0 = [1, 0]\nQ = [1, 2]\nR = [[1]]\ninput_bounds = [[0, 10]]\nfeedforward = [\"k\"]\noutput_bounds = { x1 = 2 }";
    let s = parse_str(&mpc(good)).unwrap();
    let TheoremSpec::FengMpc(m) = &s.designs[0].theorem else {
        panic!()
    };
    assert_eq!(m.q, vec![vec![1.0, 0.0], vec![0.0, 2.0]]);
    assert_eq!(m.input_bounds, Some(vec![(0.0, 10.0)]));
    assert_eq!(m.feedforward, vec![2.0]);
    assert_eq!(m.output_bounds, vec![(0, "x1".to_string(), 2.0)]);
    let e = parse_str(&mpc("Q = [1, 2]\nR = [1]")).unwrap_err().to_string();
    assert!(e.contains("designs.tw.x0") && e.contains("needs 'x0'"), "{e}");
    let e = parse_str(&mpc("x0 = [1]\nQ = [1, 2]\nR = [1]"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("designs.tw.x0") && e.contains("expected 2 values"), "{e}");
    let e = parse_str(&mpc("x0 = [1, 0]\nQ = [[1, 2], [0, 1]]\nR = [1]"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("designs.tw.Q") && e.contains("symmetric"), "{e}");
    let e = parse_str(&mpc(
        "x0 = [1, 0]\nQ = [1, 2]\nR = [1]\ninput_bounds = [[0, 10]]\nfeedforward = [12]",
    ))
    .unwrap_err()
    .to_string();
    assert!(e.contains("strictly inside"), "{e}");
    let e = parse_str(&mpc("x0 = [1, 0]\nQ = [1, 2]\nR = [1]\noutput_bounds = { x9 = 1 }"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("designs.tw.output_bounds.x9") && e.contains("unknown state"),
        "{e}"
    );
}

#[test]
fn bad_expression_syntax() {
    let e = error_after("\"k2*z\"", "\"k2*\"");
    assert!(e.contains("cannot parse expression 'k2*'"), "{e}");
    let e = error_after("\"k2*z\"", "\"-z^2\"");
    assert!(e.contains("ambiguous"), "{e}");
    let e = error_after("\"k2*z\"", "true");
    assert!(e.contains("a number or an expression string"), "{e}");
}

#[test]
fn explicit_vertices_and_parameter_overrides() {
    let src = r#"
[parameters]
a = 1
[signals]
states = ["x"]
inputs = ["u"]
[subsystems.s]
states = ["x"]
inputs = ["u"]
vertices = [{ A = [["a"]], B = [[1]] }, { A = [[2]], B = [["-a"]] }, { A = [[0]], B = [[3]] }]
[designs.d]
subsystem = "s"
theorem = "tanaka-wang"
"#;
    let s = parse_str(src).unwrap();
    assert_eq!(s.subsystems[0].vertices.as_ref().unwrap().len(), 3);
    let o = parse_with_overrides(Path::new("test.toml"), src, &[("a".into(), 7.0)]).unwrap();
    assert_eq!(o.parameters["a"], 7.0);
    let model = crate::model::sector::build(&o.subsystems[0], &o.file).unwrap();
    assert_eq!(model.rules.len(), 3);
    assert_eq!((model.rules[0].a[(0, 0)], model.rules[1].b[(0, 0)]), (7.0, -7.0));
    assert!(model.rules[0].corner.is_empty());
    let e = parse_with_overrides(Path::new("test.toml"), src, &[("q".into(), 1.0)])
        .unwrap_err()
        .to_string();
    assert!(e.contains("no parameter 'q'"), "{e}");
    let both = src.replace("vertices =", "A = [[1]]\nB = [[1]]\nvertices =");
    assert!(parse_str(&both).unwrap_err().to_string().contains("not both"));
    let with_premise = src.replace(
        "vertices =",
        "premises = [{ name = \"z\", expr = \"x\", bounds = [0, 1] }]\nvertices =",
    );
    assert!(
        parse_str(&with_premise)
            .unwrap_err()
            .to_string()
            .contains("take no premises")
    );
    let bad_dim = src.replace("{ A = [[0]], B = [[3]] }", "{ A = [[0, 1]], B = [[3]] }");
    assert!(
        parse_str(&bad_dim)
            .unwrap_err()
            .to_string()
            .contains("subsystems.s.vertices[2].A")
    );
}

/// BASE plus a second design, a rotor chain, an explicit plant and a scenario.
fn with_scenario(scenario: &str) -> String {
    format!(
        r#"{BASE}
[designs.dr]
subsystem = "plant"
theorem = "d-region"
center = -2.0
radius = 1.0

[actuators.motor]
speeds = ["w1"]
inputs = ["u"]
mix = [["k"]]
lag = 0.1
limits = {{ u = [-5, 5] }}

[plants.ode]
states = ["x1", "x2"]
signals = {{ s1 = "x1 + x2" }}
dynamics = {{ x1 = "x2", x2 = "-s1 + u" }}

{scenario}"#
    )
}

fn scenario_error(scenario: &str) -> String {
    match parse_str(&with_scenario(scenario)) {
        Ok(_) => panic!("expected an error for:\n{scenario}"),
        Err(e) => e.to_string(),
    }
}

const GOOD_SCENARIO: &str = r#"[scenarios.s]
duration = 5
plant = ["plant"]
actuator = "motor"
initial = { x1 = 0.5 }
references = { x1 = [[1, 0.2], [3, 0]] }
[[scenarios.s.runs]]
label = "a"
designs = ["tw"]
[[scenarios.s.runs]]
label = "b"
designs = ["dr"]
"#;

#[test]
fn scenarios_plants_and_actuators_parse() {
    let s = parse_str(&with_scenario(GOOD_SCENARIO)).unwrap();
    let sc = &s.scenarios[0];
    assert_eq!(sc.runs.len(), 2);
    assert_eq!(sc.references[0].value(0.5), 0.0);
    assert_eq!(sc.references[0].value(1.0), 0.2);
    assert_eq!(sc.references[0].value(3.5), 0.0);
    assert_eq!(s.actuators[0].mix, vec![vec![2.0]]);
    assert_eq!(s.plants[0].signals[0].0, "s1");
    let explicit = GOOD_SCENARIO.replace("plant = [\"plant\"]", "plant = \"ode\"");
    assert!(parse_str(&with_scenario(&explicit)).is_ok());
}

#[test]
fn scenario_errors_name_the_key() {
    let cases: &[(&str, &str, &str)] = &[
        (
            "designs = [\"dr\"]",
            "designs = [\"nope\"]",
            "scenarios.s.runs[1].designs[0]",
        ),
        (
            "designs = [\"dr\"]",
            "designs = [\"dr\", \"tw\"]",
            "input 'u' is already driven by design 'dr'",
        ),
        (
            "plant = [\"plant\"]",
            "plant = [\"ghost\"]",
            "unknown subsystem 'ghost'",
        ),
        ("plant = [\"plant\"]", "plant = \"ghost\"", "unknown plant 'ghost'"),
        ("references = { x1", "references = { x9", "scenarios.s.references.x9"),
        (
            "[[1, 0.2], [3, 0]]",
            "[[3, 0.2], [1, 0]]",
            "times must be >= 0 and increasing",
        ),
        (
            "initial = { x1 = 0.5 }",
            "initial = { q = 0.5 }",
            "'q' is not a state of the plant",
        ),
        ("duration = 5", "duration = -5", "scenarios.s.duration"),
        ("actuator = \"motor\"", "actuator = \"prop\"", "unknown actuator 'prop'"),
        ("label = \"b\"", "label = \"a\"", "label 'a' is used twice"),
    ];
    for (from, to, needle) in cases {
        assert!(GOOD_SCENARIO.contains(from), "test bug: {from}");
        let e = scenario_error(&GOOD_SCENARIO.replacen(from, to, 1));
        assert!(e.contains(needle), "'{to}': expected '{needle}' in: {e}");
        assert!(e.starts_with("test.toml"), "{e}");
    }
}

#[test]
fn plant_and_actuator_errors_name_the_key() {
    let bad_mix = with_scenario("").replace("mix = [[\"k\"]]", "mix = [[0]]");
    let e = parse_str(&bad_mix).unwrap_err().to_string();
    assert!(e.contains("actuators.motor.mix") && e.contains("singular"), "{e}");
    let missing = with_scenario("").replace("x2 = \"-s1 + u\"", "x3 = \"-s1 + u\"");
    let e = parse_str(&missing).unwrap_err().to_string();
    assert!(e.contains("plants.ode.dynamics.x2") && e.contains("missing"), "{e}");
    let unknown = with_scenario("").replace("\"-s1 + u\"", "\"-s1 + v\"");
    let e = parse_str(&unknown).unwrap_err().to_string();
    assert!(e.contains("unknown name 'v'"), "{e}");
    let lag = with_scenario("").replace("lag = 0.1", "lag = 0");
    let e = parse_str(&lag).unwrap_err().to_string();
    assert!(e.contains("actuators.motor.lag"), "{e}");
}

#[test]
fn a_declared_premise_box_is_proved_or_refused() {
    let src = |b: &str| {
        format!(
            r#"
[signals]
states = ["x", "v"]
inputs = ["u"]
[subsystems.p]
states = ["x", "v"]
inputs = ["u"]
premises = [{{ name = "c", expr = "cos(x)", bounds = [0.5, 1], box = {b} }}]
A = [[0, 1], ["c", 0]]
B = [[0], [1]]
"#
        )
    };
    let ok = parse_str(&src("{ x = [-1.0, 1.0] }")).unwrap();
    assert_eq!(
        ok.subsystems[0].premises[0].state_box.as_ref().unwrap()["x"],
        [-1.0, 1.0]
    );
    // cos(1.2) = 0.36 < 0.5: the box does not keep the premise in its bounds.
    let e = parse_str(&src("{ x = [-1.2, 1.0] }")).unwrap_err().to_string();
    assert!(
        e.contains("subsystems.p.premises[0].box: the declared box does not keep the premise in [0.5, 1]"),
        "{e}"
    );
    let e = parse_str(&src("{ v = [-1.0, 1.0] }")).unwrap_err().to_string();
    assert!(
        e.contains("cannot enclose cos(x) over the declared box: no range for 'x'"),
        "{e}"
    );
    let e = parse_str(&src("{ x = [1.0, -1.0] }")).unwrap_err().to_string();
    assert!(e.contains("expected lo < hi"), "{e}");
}

#[test]
fn theorem1_takes_a_decay_rate_and_refuses_a_negative_one() {
    let with = |a: &str| {
        BASE.replacen(
            "theorem = \"tanaka-wang\"",
            &format!("theorem = \"tanaka-wang\"\nalpha = {a}"),
            1,
        )
    };
    let s = parse_str(&with("0.5")).unwrap();
    assert_eq!(
        s.designs[0].theorem,
        TheoremSpec::TanakaWang {
            relaxation: Relaxation::TanakaWang,
            alpha: 0.5,
            constraints: Default::default(),
        }
    );
    let e = parse_str(&with("-1")).unwrap_err().to_string();
    assert!(e.contains("alpha must be ≥ 0, got -1"), "{e}");
}

#[test]
fn theorem3_takes_a_decay_rate() {
    let src = BASE.replacen(
        "theorem = \"tanaka-wang\"",
        "theorem = \"d-region\"\ncenter = -3\nradius = 1\nalpha = 0.25",
        1,
    );
    let s = parse_str(&src).unwrap();
    assert_eq!(
        s.designs[0].theorem,
        TheoremSpec::DRegion {
            center: -3.0,
            radius: 1.0,
            alpha: 0.25,
            constraints: Default::default(),
        }
    );
}

//! tsfc codegen: the generated C (compiled with the system `cc`) and Rust (compiled with
//! `rustc`, `no_std`) agree with tsfc's own evaluation of the law on random states inside and
//! outside the premise bounds; unverified designs are refused.
use assert_cmd::Command;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use tsfc::codegen::law::PdcLaw;
use tsfc::codegen::{self, ident};
use tsfc::lmi::clarabel::ClarabelSolver;
use tsfc::results::ResultsFile;
use tsfc::{spec, synth};

const DESIGNS: [&str; 7] = [
    "attitude_pdlf",
    "altitude_mpc",
    "attitude_mpc",
    "altitude_tw",
    "altitude_fly",
    "altitude_lag_fly",
    "altitude_lag_pdlf_fly",
];
const HOST_PERIOD: &str = "0.01";
const VECTORS: usize = 1200;

/// Synthesizes the quad designs and writes the results file (the numbers come from here).
fn results(dir: &Path) -> (PathBuf, ResultsFile) {
    let s = spec::load(Path::new("specs/quad.toml")).unwrap();
    let names: Vec<String> = DESIGNS.iter().map(|s| s.to_string()).collect();
    let r = synth::run(&s, &names, &ClarabelSolver::default()).unwrap();
    assert!(r.designs.iter().all(|d| d.feasible));
    let p = dir.join("results.json");
    std::fs::write(&p, serde_json::to_string(&r).unwrap()).unwrap();
    (p, r)
}

fn codegen_cli(results: &Path, lang: &str, out: &Path, extra: &[&str]) {
    Command::cargo_bin("tsfc")
        .unwrap()
        .args([
            "codegen",
            results.to_str().unwrap(),
            "--lang",
            lang,
            "-o",
            out.to_str().unwrap(),
        ])
        // The host step is for continuous designs; a discrete design alone runs at its own.
        .args(if extra.contains(&"--design") {
            vec![]
        } else {
            vec!["--period", HOST_PERIOD]
        })
        .args(extra)
        .assert()
        .code(0)
        .stdout(predicates::str::contains("flops per control step"));
}

/// Random (x, w, s, x_ref, xi): premise states up to twice their box (inside and outside).
fn vectors(law: &PdcLaw, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = StdRng::seed_from_u64(seed);
    let span = |name: &str| -> f64 {
        law.premises
            .iter()
            .find(|p| p.text.trim() == name)
            .map_or(1.5, |p| 2.0 * p.lo.abs().max(p.hi.abs()))
    };
    (0..VECTORS)
        .map(|_| {
            let mut v = Vec::new();
            for s in &law.states {
                let a = span(s);
                v.push(rng.random_range(-a..=a));
            }
            for s in &law.external {
                let a = span(s).max(300.0);
                v.push(rng.random_range(-a..=a));
            }
            for _ in &law.signals {
                v.push(rng.random_range(-1.8..=1.8));
            }
            for _ in &law.states {
                v.push(rng.random_range(-1.0..=1.0));
            }
            for _ in 0..law.n_memory() {
                v.push(rng.random_range(-1.0..=1.0));
            }
            v
        })
        .collect()
}

/// tsfc's evaluation: u, clipped, xi after the step.
fn reference(law: &PdcLaw, v: &[f64]) -> Vec<f64> {
    let (nx, nw, ns) = (law.states.len(), law.external.len(), law.signals.len());
    let (x, rest) = v.split_at(nx);
    let (w, rest) = rest.split_at(nw);
    let (s, rest) = rest.split_at(ns);
    let (r, xi0) = rest.split_at(nx);
    let mut xi = xi0.to_vec();
    let (u, clipped) = law.step(x, w, s, r, &mut xi);
    let mut out = u;
    out.push(f64::from(u8::from(clipped)));
    out.extend(xi);
    out
}

fn run_harness(exe: &Path, input: &str) -> Vec<Vec<f64>> {
    use std::io::Write;
    let mut child = std::process::Command::new(exe)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(input.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| l.split_whitespace().map(|t| t.parse::<f64>().unwrap()).collect())
        .collect()
}

fn input_text(vs: &[Vec<f64>]) -> String {
    let mut s = format!("{}\n", vs.len());
    for v in vs {
        let line: Vec<String> = v.iter().map(|x| format!("{x:e}")).collect();
        s.push_str(&line.join(" "));
        s.push('\n');
    }
    s
}

fn compare(what: &str, got: &[Vec<f64>], want: &[Vec<f64>]) {
    assert_eq!(got.len(), want.len(), "{what}: output count");
    let mut worst: f64 = 0.0;
    for (g, w) in got.iter().zip(want) {
        assert_eq!(g.len(), w.len(), "{what}: output width");
        for (a, b) in g.iter().zip(w) {
            worst = worst.max((a - b).abs());
        }
    }
    eprintln!("{what}: {} vectors, max abs difference {worst:e}", got.len());
    assert!(worst <= 1e-12, "{what}: max abs difference {worst:e}");
}

fn c_harness(law: &PdcLaw) -> String {
    let id = ident(&law.design);
    let up = id.to_uppercase();
    format!(
        r#"#include <stdio.h>
#include "{id}.h"
#define MAX1(n) ((n) > 0 ? (n) : 1)
int main(void) {{
    int n, t, k;
    if (scanf("%d", &n) != 1) return 1;
    for (t = 0; t < n; ++t) {{
        double x[MAX1({up}_NX)], w[MAX1({up}_NW)], s[MAX1({up}_NS)], r[MAX1({up}_NX)], u[MAX1({up}_NU)];
        {id}_state st;
        int clipped;
        {id}_init(&st);
        for (k = 0; k < {up}_NX; ++k) if (scanf("%lf", &x[k]) != 1) return 2;
        for (k = 0; k < {up}_NW; ++k) if (scanf("%lf", &w[k]) != 1) return 2;
        for (k = 0; k < {up}_NS; ++k) if (scanf("%lf", &s[k]) != 1) return 2;
        for (k = 0; k < {up}_NX; ++k) if (scanf("%lf", &r[k]) != 1) return 2;
        for (k = 0; k < {up}_NI; ++k) if (scanf("%lf", &st.xi[k]) != 1) return 2;
        clipped = {id}_control(x, w, s, r, &st, u);
        for (k = 0; k < {up}_NU; ++k) printf("%.17g ", u[k]);
        printf("%d", clipped);
        for (k = 0; k < {up}_NI; ++k) printf(" %.17g", st.xi[k]);
        printf("\n");
    }}
    return 0;
}}
"#
    )
}

const RUST_HARNESS: &str = r#"
#[path = "GEN"]
mod ctrl;
use std::io::Read;
fn main() {
    let mut s = String::new();
    std::io::stdin().read_to_string(&mut s).unwrap();
    let mut it = s.split_whitespace();
    let n: usize = it.next().unwrap().parse().unwrap();
    let mut next = || -> f64 { it.next().unwrap().parse().unwrap() };
    for _ in 0..n {
        let mut x = [0.0; ctrl::NX];
        let mut w = [0.0; ctrl::NW];
        let mut sg = [0.0; ctrl::NS];
        let mut r = [0.0; ctrl::NX];
        let mut st = ctrl::State::new();
        for v in x.iter_mut() { *v = next(); }
        for v in w.iter_mut() { *v = next(); }
        for v in sg.iter_mut() { *v = next(); }
        for v in r.iter_mut() { *v = next(); }
        for v in st.xi.iter_mut() { *v = next(); }
        let (u, clipped) = ctrl::control(&x, &w, &sg, &r, &mut st);
        let mut line: Vec<String> = u.iter().map(|v| format!("{v:e}")).collect();
        line.push(if clipped { "1".into() } else { "0".into() });
        line.extend(st.xi.iter().map(|v| format!("{v:e}")));
        println!("{}", line.join(" "));
    }
}
"#;

/// The directory with this build's dependency rlibs (libm among them).
fn deps_dir() -> (PathBuf, PathBuf) {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap().to_path_buf();
    let libm = std::fs::read_dir(&deps)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| {
            let n = p.file_name().unwrap().to_string_lossy();
            n.starts_with("liblibm-") && n.ends_with(".rlib")
        })
        .expect("libm rlib (a dev-dependency) in the deps folder");
    (deps, libm)
}

/// Runs `program` with `args` in `dir` and asserts that it succeeds.
fn compile<S: AsRef<std::ffi::OsStr> + std::fmt::Debug>(program: &str, args: &[S], dir: &Path) {
    let out = std::process::Command::new(program)
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{program} {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn rustc(args: &[&str], dir: &Path) {
    compile("rustc", args, dir);
}

/// Compiles with the system C compiler in strict C99 (warnings are errors); `args` are the
/// output/mode flags and the sources.
fn cc(args: &[String], dir: &Path) {
    let strict = ["-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror"].map(String::from);
    compile("cc", &[&strict[..], args].concat(), dir);
}

fn have_cc() -> bool {
    std::process::Command::new("cc")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

#[test]
fn generated_c_and_rust_match_tsfc_on_random_states() {
    let dir = tempfile::tempdir().unwrap();
    let (res_path, res) = results(dir.path());
    let (c_dir, rs_dir) = (dir.path().join("c"), dir.path().join("rs"));
    codegen_cli(&res_path, "c", &c_dir, &[]);
    codegen_cli(&res_path, "rust", &rs_dir, &[]);
    let period: f64 = HOST_PERIOD.parse().unwrap();
    for (seed, name) in DESIGNS.iter().enumerate() {
        let d = res.designs.iter().find(|d| d.name == *name).unwrap();
        let law = PdcLaw::from_result(d, &res.spec.parameters, &[], Some(period)).unwrap();
        let vs = vectors(&law, seed as u64);
        // Both inside and outside the premise box are exercised.
        let outside = vs
            .iter()
            .filter(|v| {
                let (nx, nw, ns) = (law.states.len(), law.external.len(), law.signals.len());
                let z = law.premise_values(&v[..nx], &v[nx..nx + nw], &v[nx + nw..nx + nw + ns]);
                z.iter().zip(&law.premises).any(|(z, p)| *z < p.lo || *z > p.hi)
            })
            .count();
        assert!(
            outside > 100 && outside < VECTORS - 100,
            "{name}: {outside} of {VECTORS} outside"
        );
        compile_and_compare(name, &law, &vs, &rs_dir, &c_dir);
    }
}

/// Compiles the generated Rust (also as a `no_std` rlib) and C of design `name` with
/// harnesses, runs them on `vs` and compares with tsfc's evaluation of the law.
fn compile_and_compare(name: &str, law: &PdcLaw, vs: &[Vec<f64>], rs_dir: &Path, c_dir: &Path) {
    let (deps, libm) = deps_dir();
    let extern_libm = format!("libm={}", libm.display());
    let dep_path = format!("dependency={}", deps.display());
    let want: Vec<Vec<f64>> = vs.iter().map(|v| reference(law, v)).collect();
    let input = input_text(vs);
    let id = ident(name);

    // Rust: the module compiles as no_std, and the harness agrees.
    let gen_file = rs_dir.join(format!("{id}.rs"));
    let lib = rs_dir.join(format!("nostd_{id}.rs"));
    std::fs::write(
        &lib,
        format!("#![no_std]\n#[path = \"{}\"]\npub mod ctrl;\n", gen_file.display()),
    )
    .unwrap();
    rustc(
        &[
            "--edition",
            "2021",
            "--crate-type",
            "rlib",
            "-O",
            "--extern",
            &extern_libm,
            "-L",
            &dep_path,
            lib.to_str().unwrap(),
        ],
        rs_dir,
    );
    let main = rs_dir.join(format!("main_{id}.rs"));
    std::fs::write(&main, RUST_HARNESS.replace("GEN", &gen_file.display().to_string())).unwrap();
    let exe = rs_dir.join(format!("harness_{id}"));
    rustc(
        &[
            "--edition",
            "2021",
            "-O",
            "--extern",
            &extern_libm,
            "-L",
            &dep_path,
            "-o",
            exe.to_str().unwrap(),
            main.to_str().unwrap(),
        ],
        rs_dir,
    );
    compare(&format!("{name} (Rust)"), &run_harness(&exe, &input), &want);

    // C99 with the system compiler.
    if !have_cc() {
        eprintln!("SKIPPED the C half: no `cc` on this machine");
        return;
    }
    std::fs::write(c_dir.join(format!("main_{id}.c")), c_harness(law)).unwrap();
    let exe = c_dir.join(format!("harness_{id}"));
    cc(
        &[
            "-o".into(),
            exe.display().to_string(),
            format!("main_{id}.c"),
            format!("{id}.c"),
            "-lm".into(),
        ],
        c_dir,
    );
    compare(&format!("{name} (C)"), &run_harness(&exe, &input), &want);
}

#[test]
fn generated_rotor_allocation_matches_the_reference() {
    let dir = tempfile::tempdir().unwrap();
    let (res_path, res) = results(dir.path());
    let a = &res.spec.actuators[0];
    let inv = codegen::mix_inverse(a).unwrap();
    let mut rng = StdRng::seed_from_u64(7);
    let us: Vec<Vec<f64>> = (0..VECTORS)
        .map(|_| {
            vec![
                rng.random_range(-1.0..12.0),
                rng.random_range(-0.6..0.6),
                rng.random_range(-0.6..0.6),
                rng.random_range(-0.05..0.05),
            ]
        })
        .collect();
    let want: Vec<Vec<f64>> = us
        .iter()
        .map(|u| {
            let (s, clamped, limited) = codegen::allocate(a, &inv, u);
            let mut v = s;
            v.push(clamped as f64);
            v.push(f64::from(u8::from(limited)));
            v
        })
        .collect();
    // Clamping (negative squares) and the 10 N limit both occur in the sample.
    assert!(want.iter().any(|v| v[4] > 0.0) && want.iter().any(|v| v[5] > 0.0));
    assert!(want.iter().any(|v| v[4] == 0.0 && v[5] == 0.0));
    let input = input_text(&us);
    let rs_dir = dir.path().join("rs");
    codegen_cli(&res_path, "rust", &rs_dir, &["--design", "attitude_pdlf"]);
    let (deps, libm) = deps_dir();
    let main = rs_dir.join("main_rotors.rs");
    std::fs::write(
        &main,
        format!(
            r#"#[path = "{}"]
mod rotors;
use std::io::Read;
fn main() {{
    let mut s = String::new();
    std::io::stdin().read_to_string(&mut s).unwrap();
    let mut it = s.split_whitespace().skip(1).map(|t| t.parse::<f64>().unwrap());
    while let Some(a) = it.next() {{
        let u = [a, it.next().unwrap(), it.next().unwrap(), it.next().unwrap()];
        let (w, c, l) = rotors::speeds(&u);
        println!("{{:e}} {{:e}} {{:e}} {{:e}} {{}} {{}}", w[0], w[1], w[2], w[3], c, u8::from(l));
    }}
}}
"#,
            rs_dir.join("rotors.rs").display()
        ),
    )
    .unwrap();
    let exe = rs_dir.join("rotors_harness");
    rustc(
        &[
            "--edition",
            "2021",
            "-O",
            "--extern",
            &format!("libm={}", libm.display()),
            "-L",
            &format!("dependency={}", deps.display()),
            "-o",
            exe.to_str().unwrap(),
            main.to_str().unwrap(),
        ],
        &rs_dir,
    );
    compare("rotors (Rust)", &run_harness(&exe, &input), &want);
    if !have_cc() {
        eprintln!("SKIPPED the C half: no `cc` on this machine");
        return;
    }
    let c_dir = dir.path().join("c");
    codegen_cli(&res_path, "c", &c_dir, &["--design", "attitude_pdlf"]);
    std::fs::write(
        c_dir.join("main_rotors.c"),
        r#"#include <stdio.h>
#include "rotors.h"
int main(void) {
    int n, t, lim, c;
    double u[4], w[4];
    if (scanf("%d", &n) != 1) return 1;
    for (t = 0; t < n; ++t) {
        if (scanf("%lf %lf %lf %lf", &u[0], &u[1], &u[2], &u[3]) != 4) return 2;
        c = rotors_speeds(u, w, &lim);
        printf("%.17g %.17g %.17g %.17g %d %d\n", w[0], w[1], w[2], w[3], c, lim);
    }
    return 0;
}
"#,
    )
    .unwrap();
    let exe = c_dir.join("rotors_harness");
    cc(
        &[
            "-o".into(),
            exe.display().to_string(),
            "main_rotors.c".into(),
            "rotors.c".into(),
            "-lm".into(),
        ],
        &c_dir,
    );
    compare("rotors (C)", &run_harness(&exe, &input), &want);
}

#[test]
fn single_precision_compiles_and_stays_close() {
    if !have_cc() {
        eprintln!("SKIPPED: no `cc` on this machine");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (res_path, _) = results(dir.path());
    let c_dir = dir.path().join("c32");
    codegen_cli(&res_path, "c", &c_dir, &["--float"]);
    let mut args: Vec<String> = vec!["-c".into()];
    args.extend(DESIGNS.iter().map(|d| format!("{}.c", ident(d))));
    args.push("rotors.c".into());
    cc(&args, &c_dir);
    let h = std::fs::read_to_string(c_dir.join("altitude_mpc.h")).unwrap();
    assert!(h.contains("typedef float altitude_mpc_real;"));
    let c = std::fs::read_to_string(c_dir.join("altitude_mpc.c")).unwrap();
    assert!(c.contains("cosf(") && !c.contains(" cos("), "single-precision math");
}

#[test]
fn provenance_header_and_refusal_of_unverified_designs() {
    let dir = tempfile::tempdir().unwrap();
    let (res_path, mut res) = results(dir.path());
    let out = dir.path().join("c");
    codegen_cli(&res_path, "c", &out, &["--design", "attitude_pdlf"]);
    let h = std::fs::read_to_string(out.join("attitude_pdlf.h")).unwrap();
    for needle in [
        "Generated by tsfc",
        "spec 'quadrotor'",
        "Design 'attitude_pdlf': klug-pdlf",
        "worst relative margin",
        "rule 1: dphi=hi, dtheta=hi",
    ] {
        assert!(h.contains(needle), "header lacks '{needle}':\n{h}");
    }
    // No malloc, only <math.h> when a premise needs it.
    let c = std::fs::read_to_string(out.join("attitude_pdlf.c")).unwrap();
    assert!(!c.contains("malloc") && !c.contains("<math.h>"));
    // A design whose verdict is not feasible is refused with exit 1, nothing written (the
    // file written as synth writes an unverified design: no gains, feasible = false).
    res.designs[0].verdict = tsfc::results::Verdict::NotVerified;
    res.designs[0].feasible = false;
    for rule in &mut res.designs[0].rules {
        rule.k = None;
    }
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, serde_json::to_string(&res).unwrap()).unwrap();
    let out2 = dir.path().join("none");
    Command::cargo_bin("tsfc")
        .unwrap()
        .args([
            "codegen",
            bad.to_str().unwrap(),
            "--lang",
            "rust",
            "-o",
            out2.to_str().unwrap(),
        ])
        .args(["--period", HOST_PERIOD])
        .assert()
        .code(1)
        .stderr(predicates::str::contains("only verified designs"));
    assert!(!out2.exists());
    // Bad arguments → 2.
    Command::cargo_bin("tsfc")
        .unwrap()
        .args([
            "codegen",
            res_path.to_str().unwrap(),
            "--lang",
            "c",
            "-o",
            out2.to_str().unwrap(),
            "--design",
            "nope",
        ])
        .assert()
        .code(2);
    Command::cargo_bin("tsfc")
        .unwrap()
        .args(["codegen", "Cargo.toml", "--lang", "c", "-o", out2.to_str().unwrap()])
        .assert()
        .code(2)
        .stderr(predicates::str::contains("not a tsfc results file"));
}

#[test]
fn the_simulator_applies_the_same_law_as_the_generated_code() {
    // tsfc's two evaluations of a design (the simulator's controller and the law the code is
    // generated from) agree for a design without feedforward (angle references are
    // equilibria, so u_ff = 0).
    use tsfc::sim::controller::Controller;
    use tsfc::sim::plant::Plant;
    let s = spec::load(Path::new("specs/quad.toml")).unwrap();
    let models = synth::models(&s).unwrap();
    let d = s.designs.iter().find(|d| d.name == "attitude_pdlf").unwrap();
    let model = &models[d.subsystem];
    let solver = ClarabelSolver::default();
    let result = synth::synthesize(&s, d, model, &solver).unwrap();
    let plant = Plant::new(&s, &s.scenarios.iter().find(|x| x.name == "hybrid").unwrap().plant).unwrap();
    let refs: Vec<String> = ["phi", "theta", "psi"].iter().map(|x| x.to_string()).collect();
    let mut ctrl = Controller::new(&s, d, model, &result, &plant.layout, &refs, &[], None).unwrap();
    let law = PdcLaw::from_result(&result, &s.parameters, &[], None).unwrap();
    let mut rng = StdRng::seed_from_u64(3);
    let mut worst: f64 = 0.0;
    for _ in 0..500 {
        let mut env = vec![0.0; plant.layout.len()];
        for v in env.iter_mut() {
            *v = rng.random_range(-8.0..8.0);
        }
        let omega = plant.layout.index("Omega_r").unwrap();
        env[omega] = rng.random_range(-300.0..300.0);
        let r = [
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        ];
        let u_sim = ctrl.evaluate(&env, &r, &[], &solver).u;
        let x: Vec<f64> = law.states.iter().map(|n| env[plant.layout.index(n).unwrap()]).collect();
        let xr: Vec<f64> = law
            .states
            .iter()
            .map(|n| refs.iter().position(|q| q == n).map_or(0.0, |k| r[k]))
            .collect();
        let (u_law, _) = law.step(&x, &[env[omega]], &[], &xr, &mut []);
        for (a, b) in u_sim.iter().zip(&u_law) {
            worst = worst.max((a - b).abs() / (1.0 + b.abs()));
        }
    }
    assert!(worst < 1e-13, "simulator vs generated law: {worst:e}");
}

#[test]
fn explicit_vertex_designs_without_memberships_are_refused() {
    // The 3-rule benchmark at a feasible point (a = -10, b = -1000): its vertices carry no
    // premises, so no law can blend them.
    let dir = tempfile::tempdir().unwrap();
    let path = Path::new("examples/relaxation_benchmark.toml");
    let src = std::fs::read_to_string(path).unwrap();
    let s = spec::parse_with_overrides(path, &src, &[("a".into(), -10.0), ("b".into(), -1000.0)]).unwrap();
    let r = synth::run(&s, &["tanaka_wang".to_string()], &ClarabelSolver::default()).unwrap();
    assert!(r.designs[0].feasible);
    let p = dir.path().join("bench.json");
    std::fs::write(&p, serde_json::to_string(&r).unwrap()).unwrap();
    Command::cargo_bin("tsfc")
        .unwrap()
        .args([
            "codegen",
            p.to_str().unwrap(),
            "--lang",
            "c",
            "-o",
            dir.path().join("out").to_str().unwrap(),
        ])
        .assert()
        .code(2)
        .stderr(predicates::str::contains("explicit vertices without premises"));
}

/// A constrained design's bounds clamp the generated law around its feedforward, and its
/// integral state holds while clipped (conditional integration); the generated code agrees
/// (the random-vector test above includes `altitude_fly`).
#[test]
fn a_clipped_law_holds_its_integral_state() {
    let dir = tempfile::tempdir().unwrap();
    let (_, res) = results(dir.path());
    let d = res.designs.iter().find(|d| d.name == "altitude_fly").unwrap();
    let law = PdcLaw::from_result(d, &res.spec.parameters, &[], Some(0.01)).unwrap();
    assert_eq!(law.input_bounds, Some(vec![[0.0, 10.0]]));
    assert!((law.feedforward[0] - 0.486 * 9.81).abs() < 1e-9);
    let (x, w, s) = (vec![0.0, 0.0], vec![], vec![1.0, 0.0]);
    // Far below the reference: the thrust clips at 10 N and xi holds.
    let mut xi = vec![0.25];
    let (u, clipped) = law.step(&x, &w, &s, &[-100.0, 0.0], &mut xi);
    assert!(clipped && u[0] == 10.0 && xi == [0.25], "{u:?} {xi:?}");
    // Near the reference: no clip, xi integrates T (z - z_ref).
    let (_, clipped) = law.step(&x, &w, &s, &[-0.01, 0.0], &mut xi);
    assert!(!clipped && (xi[0] - (0.25 + 0.01 * 0.01)).abs() < 1e-15, "{xi:?}");
}

/// `--period` is the host step of continuous designs: a discrete design alone with another
/// period is refused (exit 2); in a mixed selection its header says it runs at its own.
#[test]
fn a_period_that_does_not_match_a_discrete_design_is_refused_or_noted() {
    let dir = tempfile::tempdir().unwrap();
    let (res_path, _) = results(dir.path());
    let run = |args: &[&str]| {
        Command::cargo_bin("tsfc")
            .unwrap()
            .args(["codegen", res_path.to_str().unwrap(), "--lang", "c", "-o"])
            .arg(dir.path().join("out"))
            .args(args)
            .assert()
    };
    run(&["--design", "attitude_pdlf", "--period", "0.01"])
        .code(2)
        .stderr(predicates::str::contains("discrete with period 0.05 s"));
    run(&["--design", "attitude_pdlf", "--period", "0.05"]).code(0);
    run(&[
        "--design",
        "attitude_pdlf",
        "--design",
        "altitude_tw",
        "--period",
        "0.01",
    ])
    .code(0);
    let header = std::fs::read_to_string(dir.path().join("out").join("attitude_pdlf.h")).unwrap();
    assert!(
        header.contains("Note: runs at the design's period 0.05 s; --period 0.01 applies only"),
        "{header}"
    );
}

#[test]
fn the_simulator_and_the_generated_law_run_the_same_actuator_estimate() {
    // A design with the motor lag in its model (theory.md §11): at level attitude (cc = 1)
    // the simulator's equilibrium feedforward is the design's constant m g / g_act, so both
    // evaluations give the same command from the same memory [û_a; ξ], and one sampled step
    // of the law's estimate is the exact lag: û+ = e^{-T/τ} û + g (1 − e^{-T/τ}) u.
    use tsfc::sim::controller::Controller;
    use tsfc::sim::plant::Plant;
    let s = spec::load(Path::new("specs/quad.toml")).unwrap();
    let models = synth::models(&s).unwrap();
    let d = s.designs.iter().find(|d| d.name == "altitude_lag_pdlf_fly").unwrap();
    let model = &models[d.subsystem];
    assert_eq!(model.states, ["z", "dz", "act_U1", "int_z"]);
    let solver = ClarabelSolver::default();
    let result = synth::synthesize(&s, d, model, &solver).unwrap();
    let plant = Plant::new(&s, &s.scenarios.iter().find(|x| x.name == "hybrid_fly").unwrap().plant).unwrap();
    let refs = vec!["z".to_string()];
    let mut ctrl = Controller::new(&s, d, model, &result, &plant.layout, &refs, &[], None).unwrap();
    let law = PdcLaw::from_result(&result, &s.parameters, &[], None).unwrap();
    let (iz, idz) = (plant.layout.index("z").unwrap(), plant.layout.index("dz").unwrap());
    let mut rng = StdRng::seed_from_u64(5);
    let mut worst: f64 = 0.0;
    for _ in 0..300 {
        let mut env = vec![0.0; plant.layout.len()];
        env[iz] = rng.random_range(-6.0..2.0);
        env[idz] = rng.random_range(-3.0..3.0);
        let r = [rng.random_range(-5.0..0.0)];
        let memory = [rng.random_range(2.0..8.0), rng.random_range(-1.0..1.0)];
        let u_sim = ctrl.evaluate(&env, &r, &memory, &solver).u;
        let mut xi = memory.to_vec();
        let (u_law, clipped) = law.step(&[env[iz], env[idz]], &[], &[0.0, 0.0], &[r[0], 0.0], &mut xi);
        worst = worst.max((u_sim[0] - u_law[0]).abs() / (1.0 + u_law[0].abs()));
        let a = result.model.actuator.unwrap();
        let decay = (-0.1 / a.lag).exp();
        let want = decay * memory[0] + a.gain * (1.0 - decay) * u_law[0];
        assert!((xi[0] - want).abs() < 1e-12, "estimate {} vs {want}", xi[0]);
        if !clipped {
            assert!((xi[1] - (memory[1] + 0.1 * (env[iz] - r[0]))).abs() < 1e-12);
        }
    }
    assert!(worst < 1e-12, "simulator vs generated law: {worst:e}");
}

/// A law without the gravity feedforward its model needs is generated with a warning (on
/// stdout and in the header) naming the input and the missing value; with `--feedforward`, or
/// for a constrained design that carries its own, there is none.
#[test]
fn a_missing_gravity_feedforward_is_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let (results, _) = results(dir.path());
    let warn = "U1 holds the plant against its constant term with 4.7677 to 19.0706";
    let out = dir.path().join("tw");
    let run = |extra: &[&str], out: &Path| {
        Command::cargo_bin("tsfc")
            .unwrap()
            .args(["codegen", results.to_str().unwrap(), "--lang", "c", "-o"])
            .arg(out)
            .args(extra)
            .assert()
            .code(0)
            .get_output()
            .stdout
            .clone()
    };
    let stdout = String::from_utf8(run(&["--design", "altitude_tw", "--period", "0.01"], &out)).unwrap();
    assert!(
        stdout.contains(&format!("warning: design 'altitude_tw': {warn}")),
        "{stdout}"
    );
    let header = std::fs::read_to_string(out.join("altitude_tw.h")).unwrap();
    assert!(header.contains("WARNING: design 'altitude_tw'"), "{header}");
    let fed = dir.path().join("fed");
    let args = [
        "--design",
        "altitude_tw",
        "--period",
        "0.01",
        "--feedforward",
        "U1=4.768",
    ];
    let stdout = String::from_utf8(run(&args, &fed)).unwrap();
    assert!(!stdout.contains("warning"), "{stdout}");
    let own = dir.path().join("own");
    let stdout = String::from_utf8(run(&["--design", "altitude_fly", "--period", "0.01"], &own)).unwrap();
    assert!(!stdout.contains("warning"), "{stdout}");
}

/// A `sinc` premise (theory.md §12) is 1 at 0 in tsfc, in the generated C and in the Rust;
/// a NaN premise input becomes the box midpoint in all three (the state counts it), so u
/// stays finite instead of NaN.
#[test]
fn sinc_premises_and_nan_inputs_give_finite_laws() {
    let src = r#"
[signals]
states = ["x1", "x2", "m"]
inputs = ["u"]
[subsystems.p]
states = ["x1", "x2"]
inputs = ["u"]
premises = [{ name = "s", expr = "sinc(x1)*cos(m)", bounds = [0.6, 1] }]
A = [[0, 1], ["9.8*s", 0]]
B = [[0], [1]]
[designs.tw]
subsystem = "p"
theorem = "tanaka-wang"
"#;
    let s = spec::parse(Path::new("inline.toml"), src).unwrap();
    let r = synth::run(&s, &[], &ClarabelSolver::default()).unwrap();
    assert!(r.designs[0].feasible);
    let dir = tempfile::tempdir().unwrap();
    let res_path = dir.path().join("r.json");
    std::fs::write(&res_path, serde_json::to_string(&r).unwrap()).unwrap();
    let (c_dir, rs_dir) = (dir.path().join("c"), dir.path().join("rs"));
    codegen_cli(&res_path, "c", &c_dir, &["--design", "tw"]);
    codegen_cli(&res_path, "rust", &rs_dir, &["--design", "tw"]);
    let law = PdcLaw::from_result(&r.designs[0], &r.spec.parameters, &[], None).unwrap();
    assert_eq!(law.premise_values(&[0.0, 0.0], &[], &[0.0]), [1.0]);
    // (x1, x2, m, x_ref): m is a measured signal the premise reads (NaN: a sensor fault).
    let mut vs = Vec::new();
    for x1 in [0.0, 1e-9, -1e-5, 2e-4, 0.3, -1.2] {
        for m in [0.0, 0.4, f64::NAN] {
            vs.push(vec![x1, 0.5, m, 0.0, 0.0]);
        }
    }
    for v in &vs {
        let out = reference(&law, v);
        assert!(out.iter().all(|u| u.is_finite()), "{v:?} -> {out:?}");
    }
    // A NaN premise gives the law at the box midpoint s = 0.8 (memberships 1/2 each).
    assert!(law.weights(&[0.8]).iter().all(|w| (w - 0.5).abs() < 1e-12));
    let x = [0.3, 0.5];
    let (u_nan, _) = law.step(&x, &[], &[f64::NAN], &[0.0, 0.0], &mut []);
    let h = law.weights(&[0.8]);
    let u_mid: f64 = (0..2)
        .map(|i| -h[i] * (law.gains[i][0][0] * x[0] + law.gains[i][0][1] * x[1]))
        .sum();
    assert!((u_nan[0] - u_mid).abs() < 1e-12, "{u_nan:?} vs {u_mid}");
    compile_and_compare("tw", &law, &vs, &rs_dir, &c_dir);
}

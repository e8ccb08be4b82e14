//! One generated control step (`cargo bench --bench codegen`): synthesizes the 4-rule discrete
//! attitude design (Theorem 4), generates its C and Rust controllers, compiles timing harnesses
//! (cc -O2, rustc -O) and prints the median time per step over 31 batches of 100 000 steps on
//! 1024 varied states (inside and outside the premise box). Not criterion: the code under test
//! only exists after generation, so it is timed inside the compiled harnesses.
use std::path::Path;
use std::process::Command;
use tsfc::codegen::{self, CodegenOptions, Lang, Precision};
use tsfc::lmi::clarabel::ClarabelSolver;
use tsfc::{spec, synth};

const RUST: &str = r#"
#[path = "GEN"]
mod ctrl;
fn main() {
    let mut states = Vec::new();
    let mut seed: u64 = 12345;
    let mut rnd = || { seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407); ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0 };
    for _ in 0..1024 {
        let mut x = [0.0; ctrl::NX];
        for v in x.iter_mut() { *v = 8.0 * rnd(); }
        let w = [300.0 * rnd(); ctrl::NW];
        states.push((x, w));
    }
    let r = [0.0; ctrl::NX];
    let s = [0.0; ctrl::NS];
    let mut st = ctrl::State::new();
    let mut times = Vec::new();
    let mut sum = 0.0;
    for _ in 0..31 {
        let t = std::time::Instant::now();
        for k in 0..100_000usize {
            let (x, w) = &states[k & 1023];
            let (u, _) = ctrl::control(std::hint::black_box(x), w, &s, &r, &mut st);
            sum += u[0];
        }
        times.push(t.elapsed().as_secs_f64() / 100_000.0);
    }
    times.sort_by(f64::total_cmp);
    println!("{:.1} ns per step (median of 31 batches; checksum {sum:e})", times[15] * 1e9);
}
"#;

const C: &str = r#"
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "ID.h"
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }
static int cmp(const void *a, const void *b) { double x = *(const double *)a, y = *(const double *)b; return (x > y) - (x < y); }
int main(void) {
    static double xs[1024][UP_NX], ws[1024][UP_NW > 0 ? UP_NW : 1];
    double r[UP_NX] = {0}, u[UP_NU], times[31], sum = 0;
    unsigned long long seed = 12345;
    int b, k, i;
    ID_state st;
    ID_init(&st);
    for (k = 0; k < 1024; ++k) {
        for (i = 0; i < UP_NX; ++i) { seed = seed * 6364136223846793005ULL + 1442695040888963407ULL; xs[k][i] = 8.0 * ((double)(seed >> 11) / 9007199254740992.0 * 2.0 - 1.0); }
        for (i = 0; i < UP_NW; ++i) { seed = seed * 6364136223846793005ULL + 1442695040888963407ULL; ws[k][i] = 300.0 * ((double)(seed >> 11) / 9007199254740992.0 * 2.0 - 1.0); }
    }
    for (b = 0; b < 31; ++b) {
        double t = now();
        for (k = 0; k < 100000; ++k) { ID_control(xs[k & 1023], ws[k & 1023], NULL, r, &st, u); sum += u[0]; }
        times[b] = (now() - t) / 100000.0;
    }
    qsort(times, 31, sizeof(double), cmp);
    printf("%.1f ns per step (median of 31 batches; checksum %e)\n", times[15] * 1e9, sum);
    return 0;
}
"#;

fn main() {
    let s = spec::load(Path::new("specs/quad.toml")).unwrap();
    let res = synth::run(&s, &["attitude_pdlf".to_string()], &ClarabelSolver::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap();
    let libm = std::fs::read_dir(deps)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| {
            let n = p.file_name().unwrap().to_string_lossy();
            n.starts_with("liblibm-") && n.ends_with(".rlib")
        })
        .expect("libm rlib");
    for lang in [Lang::Rust, Lang::C] {
        let opts = CodegenOptions {
            lang,
            precision: Precision::F64,
            feedforward: vec![],
            period: None,
        };
        let (designs, _) = codegen::generate(&res, &[], &opts).unwrap();
        let g = &designs[0];
        for f in &g.files {
            std::fs::write(dir.path().join(&f.name), &f.text).unwrap();
        }
        let out = dir.path().join(format!("bench_{lang:?}"));
        let status = match lang {
            Lang::Rust => {
                let main = dir.path().join("bench.rs");
                std::fs::write(
                    &main,
                    RUST.replace("GEN", &dir.path().join("attitude_pdlf.rs").display().to_string()),
                )
                .unwrap();
                Command::new("rustc")
                    .args(["--edition", "2021", "-C", "opt-level=3", "--extern"])
                    .arg(format!("libm={}", libm.display()))
                    .arg("-L")
                    .arg(format!("dependency={}", deps.display()))
                    .arg("-o")
                    .arg(&out)
                    .arg(&main)
                    .status()
                    .unwrap()
            }
            Lang::C => {
                std::fs::write(
                    dir.path().join("bench.c"),
                    C.replace("UP_", "ATTITUDE_PDLF_").replace("ID", "attitude_pdlf"),
                )
                .unwrap();
                Command::new("cc")
                    .args(["-std=c99", "-O2", "-o"])
                    .arg(&out)
                    .args(["bench.c", "attitude_pdlf.c", "-lm"])
                    .current_dir(dir.path())
                    .status()
                    .unwrap()
            }
        };
        assert!(status.success(), "compiling the {lang:?} harness failed");
        let o = Command::new(&out).output().unwrap();
        println!(
            "codegen/attitude_pdlf (4 rules, {} flops, {} bytes const) {lang:?}: {}",
            g.flops,
            g.const_bytes,
            String::from_utf8_lossy(&o.stdout).trim()
        );
    }
}

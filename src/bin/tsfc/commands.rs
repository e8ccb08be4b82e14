//! One function per subcommand: turn arguments into a facade call, render the answer, pick
//! the exit code. No computation happens here.
use crate::args::*;
use crate::exit;
use crate::render;
use std::io::IsTerminal;
use std::path::Path;
use tsfc::lmi::clarabel::KktMethod;
use tsfc::sweep::{PointVerdict, SweepResult};
use tsfc::{ClarabelSolver, GridPart, TsfcError, io, to_json};

type Result<T> = std::result::Result<T, TsfcError>;

pub fn run(cli: Cli) -> Result<u8> {
    match cli.command {
        Command::Synth(a) => synth(a),
        Command::CheckControllability(a) => controllability(a),
        Command::Model(a) => model(a),
        Command::SweepTs(a) => sweep(a),
        Command::Merge(a) => merge(a),
        Command::Map(a) => map(a),
        Command::Rules(a) => rules(a),
        Command::Simulate(a) => simulate(a),
        Command::Validate(a) => validate(a),
        Command::Codegen(a) => codegen(a),
        Command::Verify(a) => verify(a),
        Command::Completions(a) => completions(a),
        Command::Man => man(),
    }
}

fn usage(m: String) -> TsfcError {
    TsfcError::Usage(m)
}

/// `OK` when every item passed, else `NEGATIVE`.
fn exit_if_all(passed: bool) -> u8 {
    if passed { exit::OK } else { exit::NEGATIVE }
}

/// A command's result on stdout: JSON with `--json`, else its text rendering.
fn print_result<T: serde::Serialize>(value: &T, json: bool, text: impl FnOnce(&T) -> String) -> Result<()> {
    if json {
        print!("{}", to_json(value)?);
    } else {
        print!("{}", text(value));
    }
    Ok(())
}

fn synth(a: SynthArgs) -> Result<u8> {
    let spec = tsfc::load_spec(&a.spec)?;
    let clarabel = ClarabelSolver {
        kkt: match a.kkt {
            KktArg::Faer => KktMethod::Faer,
            KktArg::Qdldl => KktMethod::Qdldl,
        },
        verbose: a.solver_log,
        ..Default::default()
    };
    let auto = tsfc::AutoSolver {
        reference: clarabel.clone(),
        ..Default::default()
    };
    let ipm = auto.fast.clone();
    let solver: &dyn tsfc::lmi::SdpSolver = match a.solver {
        SolverArg::Auto => &auto,
        SolverArg::Clarabel => &clarabel,
        SolverArg::Ipm => &ipm,
    };
    let options = tsfc::SynthOptions {
        max_rules: a.max_rules,
        cross_loops: match a.cross_loops {
            CrossLoopsArg::Summary => tsfc::CrossLoops::Summary,
            CrossLoopsArg::Full => tsfc::CrossLoops::Full,
        },
    };
    let results = thread_pool(a.threads)?.install(|| tsfc::synthesize_with(&spec, &a.designs, solver, &options))?;
    let text = to_json(&results)?;
    if let Some(out) = &a.output {
        io::write_atomic(out, text.as_bytes())?;
    }
    if let Some(dir) = &a.export_sdp {
        let exports = tsfc::design_sdps(&spec, &a.designs, solver, &options)?;
        let files = exports
            .iter()
            .map(|e| Ok((format!("{}.sdp.json", e.design), to_json(e)?)))
            .collect::<Result<Vec<_>>>()?;
        let refs: Vec<(&str, &[u8])> = files.iter().map(|(n, t)| (n.as_str(), t.as_bytes())).collect();
        io::write_files_atomic(dir, &refs)?;
    }
    if a.json {
        print!("{text}");
    } else {
        print!("{}", render::synth_summary(&results));
        match &a.output {
            Some(out) => println!("results written to {}", out.display()),
            None => println!("(no results file: pass -o FILE to write the JSON)"),
        }
    }
    Ok(exit_if_all(results.designs.iter().all(|d| d.feasible)))
}

fn model(a: ModelArgs) -> Result<u8> {
    let spec = tsfc::load_spec(&a.spec)?;
    let reports = tsfc::model_reports(&spec, a.subsystem.as_deref())?;
    print_result(&reports, a.json, |r| render::model_reports(r))?;
    Ok(exit::OK)
}

fn rules(a: ModelArgs) -> Result<u8> {
    let spec = tsfc::load_spec(&a.spec)?;
    let reports = tsfc::rules_reports(&spec, a.subsystem.as_deref())?;
    print_result(&reports, a.json, |r| render::rules_reports(r))?;
    Ok(exit::OK)
}

fn controllability(a: ModelArgs) -> Result<u8> {
    let spec = tsfc::load_spec(&a.spec)?;
    let reports = tsfc::controllability_reports(&spec, a.subsystem.as_deref())?;
    print_result(&reports, a.json, |r| render::controllability_reports(r))?;
    Ok(exit_if_all(reports.iter().all(|s| s.all_controllable)))
}

fn simulate(a: SimulateArgs) -> Result<u8> {
    let spec = tsfc::load_spec(&a.spec)?;
    // Flags that are wrong on their own are refused before the simulation runs.
    if let Some(max) = a.max_saturation
        && !(max.is_finite() && max >= 0.0)
    {
        return Err(tsfc::TsfcError::Usage(format!(
            "--max-saturation: expected a time >= 0 (s), got {max}"
        )));
    }
    if !a.signals.is_empty() && a.output.is_none() {
        return Err(tsfc::TsfcError::Usage(
            "--signals chooses what signals.svg plots: it needs -o DIR".into(),
        ));
    }
    let options = tsfc::SimulateOptions {
        runs: a.runs.clone(),
        integrator: a.integrator.map(Into::into),
        rtol: a.rtol,
        atol: a.atol,
        max_rows: Some(a.max_rows),
        max_steps: Some(a.max_steps),
    };
    let solver = tsfc::AutoSolver::for_verdicts();
    let mut report =
        thread_pool(a.threads)?.install(|| tsfc::simulate(&spec, a.scenario.as_deref(), &options, &solver))?;
    let extra = tsfc::spec::Requirements {
        tolerances: a.tolerances.clone(),
        settle: a.settle,
        max_saturation: a.max_saturation,
    };
    if let Some((y, _)) = a
        .tolerances
        .iter()
        .find(|(y, _)| report.runs.iter().any(|r| !r.columns.contains(y)))
    {
        return Err(tsfc::TsfcError::Usage(format!(
            "--tolerance {y}=...: '{y}' is not a recorded signal of scenario '{}'",
            report.scenario
        )));
    }
    if !extra.is_empty() {
        report.require(&extra);
    }
    if let Some((s, recorded)) = tsfc::sim::output::unrecorded_signal(&report, &a.signals) {
        return Err(tsfc::TsfcError::Usage(format!(
            "--signals: '{s}' is not a recorded signal of scenario '{}'; recorded: {}",
            report.scenario,
            recorded.join(", ")
        )));
    }
    if let Some(dir) = &a.output {
        let files = tsfc::sim::output::write_all(&report, dir, &a.signals)?;
        if !a.json {
            println!("{} files written to {}", files.len(), dir.display());
        }
    }
    if a.json {
        print!("{}", to_json(&report)?);
    } else {
        print!("{}", render::simulation(&report));
    }
    // A run that left the premise box after entering the certified set of an unconditional
    // continuous certificate contradicts what synth proved: a failure, not a warning.
    let contradiction = report
        .runs
        .iter()
        .flat_map(|r| &r.certificate)
        .any(|c| c.flag_kind == Some(tsfc::sim::certificate::FlagKind::Bug));
    Ok(exit_if_all(
        report.runs.iter().all(|r| r.diverged_at.is_none()) && !contradiction && report.requirements_met(),
    ))
}

fn validate(a: ValidateArgs) -> Result<u8> {
    let spec = tsfc::load_spec(&a.spec)?;
    for (name, v) in [("--duration", a.duration), ("--step", a.step), ("--hold", a.hold)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(usage(format!("{name} must be a positive number, got {v}")));
        }
    }
    for (name, v) in [
        ("--input-amp", a.input_amp),
        ("--signal-amp", a.signal_amp),
        ("--tolerance", a.tolerance),
        ("--min-time", a.min_time),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(usage(format!("{name} must be a non-negative number, got {v}")));
        }
        if let Some(problem) = tsfc::limits::magnitude_problem(v) {
            return Err(usage(format!("{name}: {problem}")));
        }
    }
    let steps = a.duration / a.step;
    if steps > a.max_steps {
        return Err(usage(format!(
            "--duration {} / --step {} = {steps:.3e} RK4 steps, beyond the cap of {:e}; raise it with --max-steps",
            a.duration, a.step, a.max_steps
        )));
    }
    let opts = tsfc::ValidateOptions {
        duration: a.duration,
        step: a.step,
        input_amp: a.input_amp,
        hold: a.hold,
        signal_amp: a.signal_amp,
        tolerance: a.tolerance,
        seed: a.seed,
        min_time: a.min_time,
        plant: a.plant.clone(),
    };
    let report = tsfc::validate(&spec, &a.subsystems, &opts)?;
    print_result(&report, a.json, tsfc::sim::validate::table)?;
    // A validation that compared nothing is a failure, not "all agree".
    Ok(exit_if_all(
        !report.subsystems.is_empty() && report.subsystems.iter().all(|v| v.passed),
    ))
}

fn verify(a: VerifyArgs) -> Result<u8> {
    let results = tsfc::read_results(&a.results)?;
    let checks = match &a.spec {
        Some(spec) => tsfc::verify_results_against(&results, &tsfc::load_spec(spec)?)?,
        None => tsfc::verify_results(&results)?,
    };
    print_result(&checks, a.json, |c| render::verify(&a.results, c))?;
    let claimed = checks.iter().filter(|c| c.claims_verified).count();
    if claimed == 0 {
        eprintln!("error: no design of the results file claims to be verified: nothing was checked");
    }
    let specs_match = checks.iter().all(|c| c.spec_match.as_ref().is_none_or(|m| m.passed));
    Ok(exit_if_all(
        claimed > 0 && specs_match && checks.iter().all(|c| !c.claims_verified || c.passed),
    ))
}

fn codegen(a: CodegenArgs) -> Result<u8> {
    let results = tsfc::read_results(&a.results)?;
    let mut feedforward = Vec::new();
    for f in &a.feedforward {
        let (n, v) = f
            .split_once('=')
            .ok_or_else(|| usage(format!("--feedforward {f}: expected NAME=VALUE")))?;
        let v: f64 = v
            .trim()
            .parse()
            .ok()
            .filter(|x: &f64| x.is_finite())
            .ok_or_else(|| usage(format!("--feedforward {f}: '{v}' is not a finite number")))?;
        feedforward.push((n.trim().to_string(), v));
    }
    if let Some(p) = a.period
        && !(p.is_finite() && p > 0.0)
    {
        return Err(usage(format!("--period must be positive, got {p}")));
    }
    let opts = tsfc::CodegenOptions {
        lang: match a.lang {
            LangArg::Rust => tsfc::Lang::Rust,
            LangArg::C => tsfc::Lang::C,
        },
        precision: if a.float {
            tsfc::Precision::F32
        } else {
            tsfc::Precision::F64
        },
        feedforward,
        period: a.period,
    };
    if let Some(spec) = &a.spec {
        tsfc::require_spec_match(&results, &a.designs, &tsfc::load_spec(spec)?)?;
    }
    let (designs, rotors) = tsfc::generate_code(&results, &a.designs, &opts)?;
    let files: Vec<&tsfc::GeneratedFile> = designs.iter().flat_map(|g| &g.files).chain(&rotors).collect();
    io::write_files_atomic(
        &a.output,
        &files
            .iter()
            .map(|f| (f.name.as_str(), f.text.as_bytes()))
            .collect::<Vec<_>>(),
    )?;
    if a.json {
        print!(
            "{}",
            to_json(&render::CodegenSummary::new(&designs, &rotors, &a.output))?
        );
    } else {
        print!("{}", render::codegen(&designs, &rotors, &a.output));
    }
    Ok(exit::OK)
}

fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| TsfcError::Internal(format!("thread pool: {e}")))
}

/// A progress bar on stderr when it is a terminal, hidden otherwise.
fn progress(todo: usize) -> indicatif::ProgressBar {
    if std::io::stderr().is_terminal() {
        indicatif::ProgressBar::new(todo as u64)
    } else {
        indicatif::ProgressBar::hidden()
    }
}

fn parse_shard(shard: Option<&str>) -> Result<Option<(usize, usize)>> {
    shard
        .map(tsfc::grid::parse_shard)
        .transpose()
        .map_err(|m| usage(format!("--shard: {m}")))
}

fn sweep(a: SweepArgs) -> Result<u8> {
    use tsfc::spec::Discretization;
    use tsfc::sweep::parse_grid;
    let spec = tsfc::load_spec(&a.spec)?;
    let design_periods = parse_grid(&a.design_periods).map_err(|m| usage(format!("--design-periods: {m}")))?;
    let actual_periods = match &a.actual_periods {
        Some(g) => Some(parse_grid(g).map_err(|m| usage(format!("--actual-periods: {m}")))?),
        None => None,
    };
    let shard = parse_shard(a.grid.shard.as_deref())?;
    let request = tsfc::SweepRequest {
        design: a.design.clone(),
        design_periods,
        actual_periods,
        evaluation: match a.eval {
            EvalArg::Zoh => Discretization::Zoh,
            EvalArg::Euler => Discretization::Euler,
        },
        actuator: a.actuator,
        simulate: a.simulate.clone(),
    };
    let cfg = tsfc::sweep_config(&spec, &request)?;
    let total = cfg.design_periods.len() * cfg.actual_periods.len();
    let bar = progress((0..total).filter(|i| tsfc::grid::in_shard(*i, shard)).count());
    let tick = || bar.inc(1);
    let solver = tsfc::AutoSolver::for_verdicts();
    let result = thread_pool(a.grid.threads)?.install(|| tsfc::sweep(&spec, &cfg, shard, &solver, &tick))?;
    bar.finish_and_clear();
    let exit = sweep_exit(&result, a.fail_on_unstable);
    write_grid(&GridPart::Sweep(result), a.grid.output.as_deref(), a.json)?;
    Ok(exit)
}

fn map(a: MapArgs) -> Result<u8> {
    let src = io::read_text(&a.spec, "spec")?;
    let axes = a
        .params
        .iter()
        .map(|p| tsfc::map::parse_axis(p).map_err(|m| usage(format!("--param {m}"))))
        .collect::<Result<Vec<_>>>()?;
    let designs = if a.designs.is_empty() {
        tsfc::parse_spec(&a.spec, &src)?
            .designs
            .iter()
            .map(|d| d.name.clone())
            .collect()
    } else {
        a.designs.clone()
    };
    let shard = parse_shard(a.grid.shard.as_deref())?;
    let cfg = tsfc::map::MapConfig { axes, designs };
    let total: usize = cfg.axes.iter().map(|x| x.values.len()).product();
    let bar = progress((0..total).filter(|i| tsfc::grid::in_shard(*i, shard)).count());
    let tick = || bar.inc(1);
    let solver = tsfc::AutoSolver::for_verdicts();
    let result = thread_pool(a.grid.threads)?.install(|| tsfc::map(&a.spec, &src, &cfg, shard, &solver, &tick))?;
    bar.finish_and_clear();
    write_grid(&GridPart::Map(result), a.grid.output.as_deref(), a.json)?;
    Ok(exit::OK)
}

fn merge(a: MergeArgs) -> Result<u8> {
    let parts = a
        .parts
        .iter()
        .map(|p| tsfc::read_grid_part(p))
        .collect::<Result<Vec<_>>>()?;
    let merged = tsfc::merge_parts(parts)?;
    write_grid(&merged, Some(&a.output), a.json)?;
    Ok(match &merged {
        GridPart::Sweep(s) => sweep_exit(s, a.fail_on_unstable),
        GridPart::Map(_) => exit::OK,
    })
}

/// Prints a sweep or map (text, or JSON with `--json`) and writes its files into `dir`.
fn write_grid(part: &GridPart, dir: Option<&Path>, json: bool) -> Result<()> {
    let (text, json_text, csv, kind, shard) = match part {
        GridPart::Sweep(r) => (render::sweep(r), to_json(r)?, tsfc::sweep::csv(r), "sweep", r.shard),
        GridPart::Map(r) => (render::map(r), to_json(r)?, tsfc::map::csv(r), "map", r.shard),
    };
    if json {
        print!("{json_text}");
    } else {
        print!("{text}");
    }
    let Some(dir) = dir else { return Ok(()) };
    let stem = match shard {
        Some([k, n]) => format!("{kind}-shard-{k}-of-{n}"),
        None => kind.to_string(),
    };
    if shard.is_some() {
        // Shards of one grid share a folder (each run writes its own part), so a part is
        // not a folder set: its CSV first, then its JSON (what merge reads) last.
        std::fs::create_dir_all(dir).map_err(|source| tsfc::TsfcError::Write {
            file: dir.to_path_buf(),
            source,
        })?;
        io::write_atomic(&dir.join(format!("{stem}.csv")), csv.as_bytes())?;
        io::write_atomic(&dir.join(format!("{stem}.json")), json_text.as_bytes())?;
        return note_written(dir, json);
    }
    let mut files = vec![
        (format!("{stem}.json"), json_text.into_bytes()),
        (format!("{stem}.csv"), csv.into_bytes()),
    ];
    {
        let svg = match part {
            GridPart::Sweep(r) => tsfc::sweep::svg(r)?,
            GridPart::Map(r) => tsfc::map::svg(r)?,
        };
        files.push((format!("{kind}.svg"), svg.into_bytes()));
    }
    io::write_files_atomic(
        dir,
        &files
            .iter()
            .map(|(n, b)| (n.as_str(), b.as_slice()))
            .collect::<Vec<_>>(),
    )?;
    note_written(dir, json)
}

/// "written to DIR", on stderr when stdout carries JSON.
fn note_written(dir: &Path, json: bool) -> Result<()> {
    let note = format!("written to {}", dir.display());
    if json {
        eprintln!("{note}");
    } else {
        println!("{note}");
    }
    Ok(())
}

fn sweep_exit(r: &SweepResult, fail_on_unstable: bool) -> u8 {
    let unstable = r
        .points
        .iter()
        .any(|p| p.verdict == PointVerdict::Unstable || p.simulation.as_ref().is_some_and(|s| s.diverged_at.is_some()));
    if fail_on_unstable && unstable {
        exit::NEGATIVE
    } else {
        exit::OK
    }
}

fn completions(a: CompletionsArgs) -> Result<u8> {
    use clap::CommandFactory;
    clap_complete::generate(a.shell, &mut Cli::command(), "tsfc", &mut std::io::stdout());
    Ok(exit::OK)
}

fn man() -> Result<u8> {
    use clap::CommandFactory;
    let mut out = Vec::new();
    clap_mangen::Man::new(Cli::command())
        .render(&mut out)
        .map_err(|e| TsfcError::Internal(format!("man page: {e}")))?;
    use std::io::Write;
    std::io::stdout()
        .write_all(&out)
        .map_err(|e| TsfcError::Internal(format!("stdout: {e}")))?;
    Ok(exit::OK)
}

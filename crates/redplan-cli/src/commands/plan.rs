//! `redplan plan`: the main job.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use redplan_core::planner::{PlannerKind, most_headroom_at_speed};
use redplan_core::{Elbow, Plan, plan};

use super::verify::{EngineArgs, verify_plan};
use super::{check_output_dir, check_output_file, load_scenario, print_stdout, write_file};
use crate::Outcome;
use crate::progress::Bar;

/// Arguments of `redplan plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// Scenario file (TOML, or JSON by its .json extension); the embedded default (the paper's
    /// arm and 5 mm circle) when omitted.
    pub scenario: Option<PathBuf>,
    /// Planner: `paper` (the seed's greedy search), `global` (resolution-complete), `pinv`
    /// (pseudo-inverse controller), `fixed` (constant hand orientation).
    #[arg(long, default_value = "paper", value_parser = str::parse::<PlannerKind>)]
    pub planner: Option<PlannerKind>,
    /// Write the plan as JSON (speed, planner, scenario, certificate, samples).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Write the samples as CSV (t,s,x,y,eta,rv,ra,ra_min,ra_max,q..,qd..,qdd..,tau..).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Draw the plan's figures (SVG) into this directory, as `redplan plot` does.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Plan at this one hand speed (m/s) instead of searching for the fastest: among the
    /// planner's motions at it, the one with the most torque headroom; where it fails otherwise.
    #[arg(long, value_name = "V", allow_negative_numbers = true, value_parser = parse_speed)]
    pub speed: Option<f64>,
    /// `rest`: start and end at rest, with a run-in before the seam and a run-out after it
    /// (the scenario's `[run]` table, `ends`); `seam`: the seam alone.
    #[arg(long, value_name = "ENDS", value_parser = parse_ends)]
    pub ends: Option<redplan_core::scenario::Ends>,
    /// Start at rest from this joint configuration, one value per joint (rad; m for a prismatic
    /// joint), comma-separated (`--start=-0.5,1.2,0`): the scenario's `[run] start`, reached by a
    /// transfer in joint space; needs a motion from rest to rest.
    #[arg(
        long,
        value_name = "Q,..",
        value_delimiter = ',',
        allow_negative_numbers = true
    )]
    pub start: Option<Vec<f64>>,
    /// Come to rest at this joint configuration after the run-out (the scenario's `[run] end`).
    #[arg(
        long,
        value_name = "Q,..",
        value_delimiter = ',',
        allow_negative_numbers = true
    )]
    pub end: Option<Vec<f64>>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
    /// Replay the plan in rapier (rapier2d, or rapier3d for a URDF arm) as `redplan verify` does;
    /// exit 1 when that check fails.
    #[arg(long)]
    pub verify: bool,
    /// Where `--verify` writes the replay per sample as CSV.
    #[arg(long, value_name = "FILE", requires = "verify")]
    pub verify_csv: Option<PathBuf>,
    #[command(flatten)]
    pub engine: EngineArgs,
    #[command(flatten)]
    pub threads: crate::ThreadArgs,
    #[command(flatten)]
    pub bound: super::bound::PlanBoundArgs,
}

/// Runs the subcommand.
pub fn run(args: &PlanArgs) -> anyhow::Result<Outcome> {
    args.threads.apply();
    let mut scenario = load_scenario(args.scenario.as_deref())?;
    if let Some(ends) = args.ends {
        scenario.run.ends = ends;
        scenario
            .run
            .validate(scenario.planner.periodic)
            .map_err(|e| anyhow::Error::new(e).context("--ends"))?;
    }
    if let Some(q) = &args.start {
        scenario.run.start = Some(q.clone());
    }
    if let Some(q) = &args.end {
        scenario.run.end = Some(q.clone());
    }
    check_configuration_flags(args, &scenario)?;
    let kind = args.planner.unwrap_or(PlannerKind::Paper);
    // Outputs that cannot be written are found now, not after the search.
    for file in [&args.out, &args.csv, &args.verify_csv].into_iter().flatten() {
        check_output_file(file)?;
    }
    if let Some(dir) = &args.plot {
        check_output_dir(dir)?;
    }
    if args.verify {
        args.engine.settings().validate()?;
    }
    let bound_settings = args.bound.settings()?;
    let bar = Bar::new(!args.quiet && std::io::stderr().is_terminal());
    let started = Instant::now();
    let result = match args.speed {
        Some(v) => {
            most_headroom_at_speed(&scenario, kind, v, &bar).map(|verdict| (verdict.plan, verdict.failure))
        }
        None => plan(&scenario, kind, &bar).map(|p| (Some(p), None)),
    };
    bar.finish();
    let (plan, failure) = result?;
    let wall = started.elapsed().as_secs_f64();
    let Some(plan) = plan else {
        let mut text = format!(
            "speed      {} m/s: NOT feasible with the {kind} planner\n",
            redplan_core::error::compact(args.speed.unwrap_or(0.0))
        );
        if let Some(f) = &failure {
            text.push_str(&format!(
                "fails at   s = {:.6} m ({} at the torque limits)\n",
                f.s,
                redplan_core::planner::joints_text(&f.joints)
            ));
        }
        text.push_str(&format!(
            "time       {wall:.3} s on {} threads\n",
            rayon::current_num_threads()
        ));
        print_stdout(&text)?;
        let reason = failure.map_or_else(|| "no motion found".to_string(), |f| f.reason);
        return Ok(Outcome::Failed(reason));
    };
    // The bound runs after the plan's own timing, with its own budget and time.
    let mut plan = plan;
    plan.bound = super::bound::plan_bound(&scenario, plan.speed, &bound_settings, args.quiet);
    print_summary(&plan, args.speed.is_some(), wall)?;
    if let (Some(given), Some(used)) = (scenario.arm.urdf(), plan.scenario.arm.urdf())
        && given.seed.is_empty()
    {
        let angles: Vec<String> = used
            .seed
            .iter()
            .map(|q| redplan_core::error::compact(*q))
            .collect();
        print_stdout(&format!(
            "seed       [{}] (found: arm.urdf.seed not given; the plan's scenario records it)\n",
            angles.join(", ")
        ))?;
    }
    if let Some(out) = &args.out {
        write_file(out, &plan.to_json_string())?;
    }
    if let Some(csv) = &args.csv {
        write_file(csv, &plan.to_csv_string())?;
    }
    if let Some(dir) = &args.plot {
        super::plot::print_written(&crate::figures::write_all(&plan, dir)?)?;
    }
    if args.verify {
        return verify_plan(&plan, &args.engine, args.verify_csv.as_ref());
    }
    Ok(Outcome::Success)
}

/// `--start` and `--end` against the arm's joints, each named by its flag.
fn check_configuration_flags(args: &PlanArgs, scenario: &redplan_core::Scenario) -> anyhow::Result<()> {
    if args.start.is_none() && args.end.is_none() {
        return Ok(());
    }
    let limits = match &scenario.arm {
        redplan_core::scenario::ArmSpec::Planar(arm) => arm.joint_limits(),
        redplan_core::scenario::ArmSpec::Urdf(urdf) => urdf.load()?.joint_limits(urdf.velocity_limits),
    };
    for (flag, given) in [("--start", &args.start), ("--end", &args.end)] {
        let Some(q) = given else { continue };
        let alone = redplan_core::scenario::RunSpec {
            start: (flag == "--start").then(|| q.clone()),
            end: (flag == "--end").then(|| q.clone()),
            ..scenario.run.clone()
        };
        alone
            .validate_configurations(&limits)
            .map_err(|e| anyhow::Error::new(e).context(flag))?;
    }
    Ok(())
}

/// `--ends`: `rest` or `seam`.
/// A hand speed above 0 (m/s): checked here so that the message names the flag.
fn parse_speed(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("must be a finite hand speed above 0 (m/s), got {text}")),
    }
}

fn parse_ends(text: &str) -> Result<redplan_core::scenario::Ends, String> {
    match text {
        "rest" => Ok(redplan_core::scenario::Ends::Rest),
        "seam" => Ok(redplan_core::scenario::Ends::Seam),
        _ => Err(format!("`{text}`: expected `rest` or `seam`")),
    }
}

/// The run-in and run-out of a plan from rest to rest, in a line; empty for the seam alone.
fn run_line(plan: &Plan) -> String {
    let Some(run) = &plan.run else {
        return String::new();
    };
    let c = redplan_core::error::compact;
    let lead = |l: f64, what: &str| {
        if l > 0.0 {
            format!("{what} {} m, ", c(l))
        } else {
            String::new()
        }
    };
    let before = run.transfer_in.map_or(String::new(), |[t0, t1]| {
        format!("transfer from run.start t = {t0:.6} to {t1:.6} s, ")
    });
    let after = run.transfer_out.map_or(String::new(), |[t0, t1]| {
        format!(", transfer to run.end t = {t0:.6} to {t1:.6} s")
    });
    format!(
        "run        rest to rest in {:.6} s: {}run-in {} m, {}seam t = {:.6} to {:.6} s, {}run-out {} m{}\n",
        run.duration,
        before,
        c(run.run_in_length),
        lead(run.lead_in, "lead-in"),
        run.seam_interval[0],
        run.seam_interval[1],
        lead(run.lead_out, "lead-out"),
        c(run.run_out_length),
        after,
    )
}

/// The elbow branch in words.
pub fn elbow_words(elbow: Elbow) -> &'static str {
    match elbow {
        Elbow::Positive => "positive elbow (q2 >= 0)",
        Elbow::Negative => "negative elbow (q2 <= 0)",
    }
}

/// What the certificate's torque ratios are taken against, and with a margin or a model-error
/// box the ratios to the full limits and of the nominal model too.
fn torque_reference(plan: &Plan) -> String {
    let cert = &plan.certificate;
    let list = |values: &[f64]| {
        values
            .iter()
            .map(|r| format!("{r:.4}"))
            .collect::<Vec<_>>()
            .join(" / ")
    };
    let robust = plan.scenario.planner.model_error.is_some();
    let mut text = match (cert.torque_margin > 0.0, robust) {
        (false, false) => return "limit".to_string(),
        (true, false) => format!("limit less the {:.1} % margin", 100.0 * cert.torque_margin),
        (false, true) => "limit, worst case over the model-error box".to_string(),
        (true, true) => format!(
            "limit less the {:.1} % margin, worst case over the model-error box",
            100.0 * cert.torque_margin
        ),
    };
    text.push_str(&format!(
        "; {} of the full limits",
        list(&cert.max_torque_ratio_full_limits)
    ));
    if let Some(nominal) = &cert.max_nominal_torque_ratio {
        text.push_str(&format!(
            "; nominal model {} of the reduced limits",
            list(nominal)
        ));
    }
    text
}

/// With a `[collision]` section, the clearance line: the smallest distance, its pair and the
/// distance proven between the samples.
fn clearance_line(plan: &Plan) -> String {
    let cert = &plan.certificate;
    match (
        cert.min_clearance,
        cert.proven_clearance,
        &cert.closest_pair,
        &plan.scenario.collision,
    ) {
        (Some(min), Some(proven), Some([link, other]), Some(spec)) => format!(
            "clearance  {} m closest ('{link}' to '{other}'), {} m proven between samples (asked {} m)\n",
            redplan_core::error::compact(min),
            redplan_core::error::compact(proven),
            redplan_core::error::compact(spec.clearance)
        ),
        _ => String::new(),
    }
}

/// The short summary on stdout.
pub fn print_summary(plan: &Plan, asked: bool, wall: f64) -> anyhow::Result<()> {
    let cert = &plan.certificate;
    let what = if asked { "feasible" } else { "fastest" };
    let ratios: Vec<String> = cert
        .max_torque_ratio
        .iter()
        .enumerate()
        .map(|(i, r)| format!("joint {} {:.4}", i + 1, r))
        .collect();
    // A joint without a speed limit has no velocity ratio (null in the certificate).
    let limited = limited_joints(&cert.max_velocity_ratio);
    let velocity = if limited.is_empty() {
        "no joint speed limits".to_string()
    } else {
        format!("{} of limit", limited.join(", "))
    };
    // Only a scenario with torque-rate limits has a torque-rate line.
    let rates = limited_joints(&cert.max_torque_rate_ratio);
    let torque_rate = if rates.is_empty() {
        String::new()
    } else {
        format!("torque rate {} of limit\n", rates.join(", "))
    };
    let torque_reference = torque_reference(plan);
    let headroom = plan.stats.headroom.map_or_else(String::new, |h| {
        format!(
            "headroom   {h:.4} = 1 - the worst torque ratio: {}\n",
            plan.stats.method
        )
    });
    let clearance = clearance_line(plan);
    let text = format!(
        "scenario   {}\nplanner    {}, {}\nspeed      {:.4} m/s ({what}, certified)\n\
         torque     {} of {torque_reference} (worst: joint {} at t = {:.6} s; joints count from 1 at the base)\n\
         {headroom}velocity   {velocity}\n{torque_rate}{clearance}{}{}\
         checked    {} points; path error {:.1e} m; samples {}\nrollouts   {}\n\
         time       {wall:.3} s on {} threads\n",
        plan.scenario.name,
        plan.planner,
        if plan.scenario.is_spatial() {
            "the seed's IK branch"
        } else {
            elbow_words(plan.elbow)
        },
        plan.speed,
        ratios.join(", "),
        cert.worst_joint,
        cert.worst_t,
        run_line(plan),
        super::bound::bound_line(&plan.bound),
        cert.points_checked,
        cert.max_path_error,
        plan.samples.len(),
        plan.stats.rollouts,
        plan.stats.threads,
    );
    print_stdout(&text)
}

/// `joint i ratio` for every joint that has the limit (a joint without one has no ratio).
fn limited_joints(ratios: &[Option<f64>]) -> Vec<String> {
    ratios
        .iter()
        .enumerate()
        .filter_map(|(i, r)| r.map(|r| format!("joint {} {:.4}", i + 1, r)))
        .collect()
}

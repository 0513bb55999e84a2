//! Slurm as the engine of a sweep: one `sbatch --array` job whose N tasks
//! each compute one shard (`sweep SPEC --out DIR --shard I/N`), plus a
//! finalising job (`sweep SPEC --out DIR --resume`) that Slurm starts only
//! after every task succeeded (`--dependency=afterok:<array job>`).
//!
//! [`Plan`] renders the two batch scripts (pure, so `--dry-run` and the tests
//! need no Slurm), [`submit`] writes them with a frozen copy of the spec into
//! `DIR.slurm/` beside the store (inside it, zarr-python would warn about a
//! folder that is no Zarr node on every open) and submits them, [`wait`] follows the jobs through
//! `scontrol show job` (no accounting database needed) until the finalising
//! job ended or can never start, and names the tasks that failed.
//!
//! Every path in the scripts is absolute: tasks run on other nodes, in other
//! working directories, and read DIR through a shared file system.

use std::fmt::Write as _;
use std::io;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use crate::fsutil::write_atomic;

/// Suffix of the folder beside the sweep directory (`DIR.slurm`) that holds
/// the scripts, the spec copy the tasks read and the tasks' logs.
pub const SCRIPTS_SUFFIX: &str = ".slurm";

/// Failures of a Slurm submission or of waiting for it.
#[derive(Debug, thiserror::Error)]
pub enum SlurmError {
    #[error("`{program}` was not found on PATH: install Slurm's client commands (Debian: apt-get install slurm-client) or run on a node of the cluster")]
    Missing { program: String },
    #[error("--tasks must be between 1 and {max} (the cluster's MaxArraySize), got {value}")]
    Tasks { value: u64, max: u64 },
    #[error("--tasks must be at least 1 (one array task per shard), got 0")]
    NoTasks,
    #[error("{field}: {path} {reason}")]
    BadPath {
        field: &'static str,
        path: PathBuf,
        reason: &'static str,
    },
    #[error("--sbatch-arg {arg:?}: {reason}")]
    BadSbatchArg { arg: String, reason: &'static str },
    #[error("`{command}` failed ({status}): {stderr}")]
    Failed {
        command: String,
        status: String,
        stderr: String,
    },
    #[error("`{command}` printed {output:?}, not what Slurm prints")]
    Unexpected { command: String, output: String },
    #[error("Slurm no longer knows job {job} (finished jobs are forgotten after MinJobAge); see the logs in {logs}")]
    Vanished { job: String, logs: PathBuf },
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: io::Error },
}

/// Everything that goes into the two batch scripts.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The flapscape binary the tasks run (absolute).
    pub program: PathBuf,
    /// The sweep directory (absolute).
    pub out: PathBuf,
    /// `DIR.slurm` beside it: scripts, the spec copy, logs.
    pub scripts: PathBuf,
    /// Number of array tasks, one shard each.
    pub tasks: u64,
    /// Flags given to every `sweep` (`--chunk`, `--backend`, …).
    pub sweep_args: Vec<String>,
    /// Extra arguments for both `sbatch` calls (`--partition=…`, `--time=…`).
    pub sbatch_args: Vec<String>,
    /// How each task picks its GPU adapter, if the script sets one.
    pub adapter_map: Option<AdapterMap>,
}

/// How array tasks that share a multi-GPU node spread over its adapters:
/// the script exports `FLAPSCAPE_ADAPTER` (an index into `flapscape
/// devices`), which Vulkan needs because it ignores `CUDA_VISIBLE_DEVICES`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AdapterMap {
    /// `SLURM_LOCALID`, the task's rank on its node (for job steps with
    /// several tasks per node; 0 in a one-task array job).
    LocalId,
    /// The array task id modulo K: K GPUs on a node shared by the tasks.
    Cycle(u32),
}

impl std::str::FromStr for AdapterMap {
    type Err = String;

    fn from_str(s: &str) -> Result<AdapterMap, String> {
        if s == "localid" {
            return Ok(AdapterMap::LocalId);
        }
        match s.strip_prefix("cycle:").map(str::parse::<u32>) {
            Some(Ok(k)) if k >= 1 => Ok(AdapterMap::Cycle(k)),
            _ => Err(format!(
                "{s:?}: expected `localid` or `cycle:K` with K ≥ 1 GPUs per node"
            )),
        }
    }
}

/// Characters that Slurm's `#SBATCH` parser or its `%` file-name patterns
/// would mangle in the log paths.
const SLURM_UNSAFE: &[char] = &['%', '"', '\'', '\\', ' ', '\t', '\n', '\r'];

/// `path` as absolute UTF-8 text (scripts are text), or a typed error.
fn absolute(field: &'static str, path: &Path) -> Result<PathBuf, SlurmError> {
    let abs = std::path::absolute(path).map_err(|source| SlurmError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if abs.to_str().is_none() {
        return Err(SlurmError::BadPath {
            field,
            path: abs,
            reason: "is not valid UTF-8",
        });
    }
    Ok(abs)
}

/// Quote `s` for a POSIX shell (single quotes; `'` as `'\''`).
pub fn shell_quote(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@".contains(c));
    if plain {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

fn text(p: &Path) -> &str {
    p.to_str().expect("checked UTF-8 in Plan::new")
}

impl Plan {
    /// A plan with checked, absolute paths. `program` is the binary the
    /// tasks run (usually `std::env::current_exe()`).
    pub fn new(
        program: &Path,
        out: &Path,
        tasks: u64,
        sweep_args: Vec<String>,
        sbatch_args: Vec<String>,
        adapter_map: Option<AdapterMap>,
    ) -> Result<Plan, SlurmError> {
        let program = absolute("--program", program)?;
        let out = absolute("--out", out)?;
        if text(&out).contains(SLURM_UNSAFE) {
            return Err(SlurmError::BadPath {
                field: "--out",
                path: out,
                reason: "contains a space, quote, backslash or '%', which Slurm's log-file patterns do not take; pick a plainer directory name",
            });
        }
        let scripts = match (out.parent(), out.file_name()) {
            (Some(parent), Some(name)) => {
                let mut name = name.to_os_string();
                name.push(SCRIPTS_SUFFIX);
                parent.join(name)
            }
            _ => {
                return Err(SlurmError::BadPath {
                    field: "--out",
                    path: out,
                    reason: "has no directory name (the scripts go beside it, in NAME.slurm)",
                })
            }
        };
        if tasks == 0 {
            return Err(SlurmError::NoTasks);
        }
        for arg in &sbatch_args {
            if arg.chars().any(char::is_control) {
                return Err(SlurmError::BadSbatchArg {
                    arg: arg.clone(),
                    reason: "contains a control character (newline, tab, …), which has no place in an sbatch option",
                });
            }
            if arg.starts_with("--array") || arg.starts_with("-a") {
                return Err(SlurmError::BadSbatchArg {
                    arg: arg.clone(),
                    reason: "the array is set by --tasks",
                });
            }
            if arg.starts_with("--dependency") || arg.starts_with("-d") {
                return Err(SlurmError::BadSbatchArg {
                    arg: arg.clone(),
                    reason: "the finalising job's dependency is set by flapscape",
                });
            }
        }
        Ok(Plan {
            program,
            out,
            scripts,
            tasks,
            sweep_args,
            sbatch_args,
            adapter_map,
        })
    }

    /// `DIR.slurm`: scripts, the spec copy, logs.
    pub fn scripts_dir(&self) -> PathBuf {
        self.scripts.clone()
    }

    /// The copy of the spec every task reads (frozen at submission, so an
    /// edit of the original cannot give tasks different specs).
    pub fn spec_copy(&self) -> PathBuf {
        self.scripts_dir().join("spec.json")
    }

    pub fn array_script_path(&self) -> PathBuf {
        self.scripts_dir().join("sweep.sbatch")
    }

    pub fn finalise_script_path(&self) -> PathBuf {
        self.scripts_dir().join("finalise.sbatch")
    }

    pub fn logs_dir(&self) -> PathBuf {
        self.scripts_dir().join("logs")
    }

    /// The log of array task `index` of job `array_job`.
    pub fn task_log(&self, array_job: &str, index: u64) -> PathBuf {
        self.logs_dir()
            .join(format!("sweep-{array_job}_{index}.log"))
    }

    /// The log of the finalising job.
    pub fn finalise_log(&self, job: &str) -> PathBuf {
        self.logs_dir().join(format!("finalise-{job}.log"))
    }

    /// The `sweep` command line, shell-quoted, with `extra` flags at the end.
    fn sweep_command(&self, extra: &str) -> String {
        let mut cmd = format!(
            "{} sweep {} --out {}",
            shell_quote(text(&self.program)),
            shell_quote(text(&self.spec_copy())),
            shell_quote(text(&self.out)),
        );
        for a in &self.sweep_args {
            cmd.push(' ');
            cmd.push_str(&shell_quote(a));
        }
        cmd.push_str(extra);
        cmd
    }

    /// The `#!` line and the `#SBATCH` directives (sbatch reads them only
    /// before the first command), then comments and `set -euo pipefail`.
    fn header(&self, out: &mut String, directives: &[String], what: &str) {
        let _ = writeln!(out, "#!/bin/bash");
        for d in directives {
            let _ = writeln!(out, "#SBATCH {d}");
        }
        let _ = writeln!(out, "# {what}");
        let _ = writeln!(
            out,
            "# Written by flapscape {}; submitted with extra sbatch arguments: {}",
            env!("CARGO_PKG_VERSION"),
            if self.sbatch_args.is_empty() {
                "(none)".to_string()
            } else {
                self.sbatch_args
                    .iter()
                    .map(|a| shell_quote(a))
                    .collect::<Vec<_>>()
                    .join(" ")
            }
        );
        let _ = writeln!(out, "set -euo pipefail");
    }

    /// The array job: task I computes shard I of N.
    pub fn array_script(&self) -> String {
        let mut s = String::new();
        let log = self.logs_dir().join("sweep-%A_%a.log");
        self.header(
            &mut s,
            &[
                "--job-name=flapscape-sweep".into(),
                format!("--array=0-{}", self.tasks - 1),
                format!("--output={}", text(&log)),
                "--open-mode=append".into(),
            ],
            &format!(
                "One shard of the sweep in {} per array task ({} tasks).",
                text(&self.out),
                self.tasks
            ),
        );
        // The shard is the task id itself (not id - min), so that one failed
        // task resubmitted by hand (`sbatch --array=I sweep.sbatch`) redoes
        // shard I.
        let _ = writeln!(s, "shard=$SLURM_ARRAY_TASK_ID");
        match self.adapter_map {
            None => {}
            Some(AdapterMap::LocalId) => {
                let _ = writeln!(s, "# The task's rank on its node picks the GPU adapter.");
                let _ = writeln!(s, "export FLAPSCAPE_ADAPTER=\"${{SLURM_LOCALID:-0}}\"");
            }
            Some(AdapterMap::Cycle(k)) => {
                let _ = writeln!(
                    s,
                    "# {k} GPU adapters per node, dealt to the tasks in turn."
                );
                let _ = writeln!(
                    s,
                    "export FLAPSCAPE_ADAPTER=$(( SLURM_ARRAY_TASK_ID % {k} ))"
                );
            }
        }
        let _ = writeln!(
            s,
            "exec {}",
            self.sweep_command(&format!(" --shard \"$shard/{}\"", self.tasks))
        );
        s
    }

    /// The finalising job: computes any chunk no task finished, then
    /// assembles and verifies the store.
    pub fn finalise_script(&self) -> String {
        let mut s = String::new();
        let log = self.logs_dir().join("finalise-%j.log");
        self.header(
            &mut s,
            &[
                "--job-name=flapscape-finalise".into(),
                format!("--output={}", text(&log)),
                "--open-mode=append".into(),
            ],
            &format!(
                "Finalises the sweep in {} once every array task succeeded.",
                text(&self.out)
            ),
        );
        let _ = writeln!(s, "exec {}", self.resume_command());
        s
    }

    /// The finalising command line (shell-quoted): also what a user runs by
    /// hand after fixing a failed task.
    pub fn resume_command(&self) -> String {
        self.sweep_command(" --resume")
    }

    /// Arguments of the `sbatch` call for the array job (script last).
    pub fn array_sbatch_args(&self) -> Vec<String> {
        let mut a = vec!["--parsable".to_string()];
        a.extend(self.sbatch_args.iter().cloned());
        a.push(text(&self.array_script_path()).to_string());
        a
    }

    /// Arguments of the `sbatch` call for the finalising job.
    pub fn finalise_sbatch_args(&self, array_job: &str) -> Vec<String> {
        let mut a = vec![
            "--parsable".to_string(),
            format!("--dependency=afterok:{array_job}"),
        ];
        a.extend(self.sbatch_args.iter().cloned());
        a.push(text(&self.finalise_script_path()).to_string());
        a
    }
}

/// Whether an executable file `name` is in a directory of `PATH`.
fn on_path(name: &str) -> bool {
    std::env::var_os("PATH").is_some_and(|paths| {
        std::env::split_paths(&paths).any(|d| {
            let p = d.join(name);
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt;
                p.metadata()
                    .is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
            }
            #[cfg(not(unix))]
            p.is_file()
        })
    })
}

/// Run a Slurm client command, returning its stdout.
fn slurm_command(program: &str, args: &[String]) -> Result<String, SlurmError> {
    let shown = format!("{program} {}", args.join(" "));
    let out = Command::new(program).args(args).output().map_err(|e| {
        if e.kind() == io::ErrorKind::NotFound {
            SlurmError::Missing {
                program: program.to_string(),
            }
        } else {
            SlurmError::Io {
                path: PathBuf::from(program),
                source: e,
            }
        }
    })?;
    if !out.status.success() {
        return Err(SlurmError::Failed {
            command: shown,
            status: out.status.to_string(),
            stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        });
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// The job id `sbatch --parsable` printed (`id` or `id;cluster`).
pub fn parse_parsable(command: &str, stdout: &str) -> Result<String, SlurmError> {
    let id = stdout.trim().split(';').next().unwrap_or("").trim();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(SlurmError::Unexpected {
            command: command.to_string(),
            output: stdout.to_string(),
        });
    }
    Ok(id.to_string())
}

fn sbatch(args: &[String]) -> Result<String, SlurmError> {
    let stdout = slurm_command("sbatch", args)?;
    parse_parsable("sbatch --parsable", &stdout)
}

/// The cluster's MaxArraySize (the largest array index is one less), when
/// `scontrol show config` tells it.
pub fn max_array_size() -> Result<Option<u64>, SlurmError> {
    let cfg = slurm_command("scontrol", &["show".into(), "config".into()])?;
    Ok(cfg.lines().find_map(|l| {
        let (k, v) = l.split_once('=')?;
        (k.trim() == "MaxArraySize")
            .then(|| v.trim().parse().ok())
            .flatten()
    }))
}

/// The two submitted jobs.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Submitted {
    pub array_job: String,
    pub finalise_job: String,
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), SlurmError> {
    write_atomic(path, bytes).map_err(|source| SlurmError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Write the scripts and the spec copy (atomically) and submit both jobs.
/// Checks `--tasks` against the cluster's MaxArraySize first. When the
/// finalising job cannot be submitted the array job is cancelled, so no
/// half-submitted sweep is left queued.
pub fn submit(plan: &Plan, spec_bytes: &[u8]) -> Result<Submitted, SlurmError> {
    for program in ["sbatch", "scontrol"] {
        if !on_path(program) {
            return Err(SlurmError::Missing {
                program: program.to_string(),
            });
        }
    }
    if let Some(max) = max_array_size()? {
        if plan.tasks > max {
            return Err(SlurmError::Tasks {
                value: plan.tasks,
                max,
            });
        }
    }
    let logs = plan.logs_dir();
    std::fs::create_dir_all(&logs).map_err(|source| SlurmError::Io {
        path: logs.clone(),
        source,
    })?;
    write_file(&plan.spec_copy(), spec_bytes)?;
    write_file(&plan.array_script_path(), plan.array_script().as_bytes())?;
    write_file(
        &plan.finalise_script_path(),
        plan.finalise_script().as_bytes(),
    )?;
    let array_job = sbatch(&plan.array_sbatch_args())?;
    match sbatch(&plan.finalise_sbatch_args(&array_job)) {
        Ok(finalise_job) => Ok(Submitted {
            array_job,
            finalise_job,
        }),
        Err(e) => {
            // Best effort: the submission error is the one to report.
            let _ = slurm_command("scancel", std::slice::from_ref(&array_job));
            Err(e)
        }
    }
}

/// A job's state as `scontrol show job` names it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct JobRecord {
    /// Array task ids this record stands for (one, or a pending range).
    pub tasks: Vec<u64>,
    /// `PENDING`, `RUNNING`, `COMPLETED`, `FAILED`, …
    pub state: String,
    /// Why it waits (`Dependency`, `DependencyNeverSatisfied`, …).
    pub reason: String,
    /// `exit:signal`.
    pub exit_code: String,
}

/// Slurm job states after which a job will not run again.
pub fn is_terminal(state: &str) -> bool {
    matches!(
        state,
        "COMPLETED"
            | "FAILED"
            | "CANCELLED"
            | "TIMEOUT"
            | "NODE_FAIL"
            | "OUT_OF_MEMORY"
            | "BOOT_FAIL"
            | "DEADLINE"
            | "PREEMPTED"
            | "REVOKED"
            | "SPECIAL_EXIT"
    )
}

/// Task ids in an `ArrayTaskId` value: `3`, `0-7`, `1,4-6`, `0-99%4`.
pub fn parse_task_ids(value: &str) -> Option<Vec<u64>> {
    let value = value.split('%').next()?;
    let mut ids = Vec::new();
    for part in value.split(',') {
        let (a, b, step) = match part.split_once('-') {
            Some((a, rest)) => {
                let (b, step) = match rest.split_once(':') {
                    Some((b, s)) => (b, s.parse().ok()?),
                    None => (rest, 1u64),
                };
                (a.parse::<u64>().ok()?, b.parse::<u64>().ok()?, step)
            }
            None => {
                let a = part.parse::<u64>().ok()?;
                (a, a, 1)
            }
        };
        if step == 0 || b < a {
            return None;
        }
        ids.extend((a..=b).step_by(step as usize));
    }
    Some(ids)
}

/// The records of `scontrol --oneliner show job ID` (one line each).
pub fn parse_show_job(output: &str) -> Vec<JobRecord> {
    output
        .lines()
        .filter(|l| l.contains("JobState="))
        .map(|line| {
            let field = |key: &str| {
                line.split_whitespace()
                    .find_map(|t| t.strip_prefix(key).and_then(|r| r.strip_prefix('=')))
                    .unwrap_or("")
                    .to_string()
            };
            JobRecord {
                tasks: parse_task_ids(&field("ArrayTaskId")).unwrap_or_default(),
                state: field("JobState"),
                reason: field("Reason"),
                exit_code: field("ExitCode"),
            }
        })
        .collect()
}

/// The current records of job `id` (all tasks of an array job).
pub fn show_job(id: &str) -> Result<Option<Vec<JobRecord>>, SlurmError> {
    match slurm_command(
        "scontrol",
        &["--oneliner".into(), "show".into(), "job".into(), id.into()],
    ) {
        Ok(out) => Ok(Some(parse_show_job(&out))),
        Err(SlurmError::Failed { stderr, .. }) if stderr.contains("Invalid job id") => Ok(None),
        Err(e) => Err(e),
    }
}

/// One array task that did not complete.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TaskFailure {
    /// The task's index, which is its shard.
    pub index: u64,
    /// `ARRAY_INDEX`, as Slurm names the task.
    pub job: String,
    pub state: String,
    pub exit_code: String,
    pub log: PathBuf,
}

/// How the submission ended.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Every task and the finalising job completed.
    Completed,
    /// Some tasks failed, so the finalising job never ran (and was cancelled).
    TasksFailed(Vec<TaskFailure>),
    /// The tasks succeeded but the finalising job did not.
    FinaliseFailed {
        state: String,
        exit_code: String,
        log: PathBuf,
    },
}

/// A snapshot for progress output: task counts by state and the finalising
/// job's state.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Progress {
    pub pending: u64,
    pub running: u64,
    pub completed: u64,
    pub failed: u64,
    pub finalise: String,
}

/// Failed `scontrol` queries in a row that [`wait`] tolerates.
const QUERY_RETRIES: u32 = 5;

/// Follow the two jobs until the finalising job ended, or can never run
/// because a task failed (then it is cancelled, once every task has ended,
/// and the failed tasks are returned). `on_progress` sees each change.
pub fn wait(
    plan: &Plan,
    sub: &Submitted,
    poll: Duration,
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<Outcome, SlurmError> {
    let mut last = None;
    // A busy controller may time out a query now and then: retry a few
    // times before giving up.
    let show = |id: &str| {
        let mut tries = 0;
        loop {
            match show_job(id) {
                Err(SlurmError::Failed { .. }) if tries < QUERY_RETRIES => {
                    tries += 1;
                    std::thread::sleep(poll);
                }
                r => return r,
            }
        }
    };
    loop {
        let fin = show(&sub.finalise_job)?.ok_or_else(|| SlurmError::Vanished {
            job: sub.finalise_job.clone(),
            logs: plan.logs_dir(),
        })?;
        let fin = fin
            .into_iter()
            .next()
            .ok_or_else(|| SlurmError::Unexpected {
                command: format!("scontrol show job {}", sub.finalise_job),
                output: String::new(),
            })?;
        let tasks = show(&sub.array_job)?.unwrap_or_default();
        let mut p = Progress {
            finalise: if fin.reason.is_empty() || fin.reason == "None" {
                fin.state.clone()
            } else {
                format!("{} ({})", fin.state, fin.reason)
            },
            ..Progress::default()
        };
        let mut failures = Vec::new();
        for r in &tasks {
            let n = r.tasks.len() as u64;
            match r.state.as_str() {
                "PENDING" => p.pending += n,
                "COMPLETED" => p.completed += n,
                s if is_terminal(s) => {
                    p.failed += n;
                    for &index in &r.tasks {
                        failures.push(TaskFailure {
                            index,
                            job: format!("{}_{index}", sub.array_job),
                            state: r.state.clone(),
                            exit_code: r.exit_code.clone(),
                            log: plan.task_log(&sub.array_job, index),
                        });
                    }
                }
                _ => p.running += n,
            }
        }
        if last.as_ref() != Some(&p) {
            on_progress(&p);
            last = Some(p.clone());
        }
        let tasks_done = p.pending == 0 && p.running == 0;
        match fin.state.as_str() {
            "COMPLETED" => return Ok(Outcome::Completed),
            s if is_terminal(s) && failures.is_empty() => {
                return Ok(Outcome::FinaliseFailed {
                    state: fin.state.clone(),
                    exit_code: fin.exit_code.clone(),
                    log: plan.finalise_log(&sub.finalise_job),
                })
            }
            _ if !failures.is_empty() && tasks_done => {
                if !is_terminal(&fin.state) {
                    // afterok can no longer be met: the job would wait forever.
                    slurm_command("scancel", std::slice::from_ref(&sub.finalise_job))?;
                }
                failures.sort_by_key(|f| f.index);
                return Ok(Outcome::TasksFailed(failures));
            }
            _ => {}
        }
        std::thread::sleep(poll);
    }
}

/// Whether a Slurm controller answers here (`sinfo` runs and succeeds).
pub fn cluster_answers() -> bool {
    Command::new("sinfo")
        .arg("--noheader")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan() -> Plan {
        Plan::new(
            Path::new("/opt/flap scape/bin/flapscape"),
            Path::new("/shared/sweeps/run1"),
            3,
            vec![
                "--chunk".into(),
                "64".into(),
                "--backend".into(),
                "cpu".into(),
            ],
            vec!["--partition=gpu".into()],
            None,
        )
        .unwrap()
    }

    #[test]
    fn array_script_runs_shard_i_of_n_with_the_sweep_flags() {
        let s = plan().array_script();
        assert!(
            s.starts_with("#!/bin/bash\n#SBATCH --job-name=flapscape-sweep\n#SBATCH --array=0-2\n")
        );
        // sbatch stops reading directives at the first command.
        let first_command = s.find("\nset ").unwrap();
        assert!(s.rfind("#SBATCH").unwrap() < first_command);
        assert!(s.contains("#SBATCH --output=/shared/sweeps/run1.slurm/logs/sweep-%A_%a.log\n"));
        assert!(s.contains(
            "exec '/opt/flap scape/bin/flapscape' sweep /shared/sweeps/run1.slurm/spec.json \
             --out /shared/sweeps/run1 --chunk 64 --backend cpu --shard \"$shard/3\"\n"
        ));
        assert!(!s.contains("FLAPSCAPE_ADAPTER"));
    }

    #[test]
    fn finalise_script_resumes_with_the_same_flags() {
        let s = plan().finalise_script();
        assert!(s.contains("--chunk 64 --backend cpu --resume\n"));
        assert!(!s.contains("--array"));
        assert!(!s.contains("--shard"));
    }

    #[test]
    fn finalise_depends_on_the_array_and_user_args_come_before_the_script() {
        let p = plan();
        assert_eq!(
            p.finalise_sbatch_args("41"),
            vec![
                "--parsable",
                "--dependency=afterok:41",
                "--partition=gpu",
                "/shared/sweeps/run1.slurm/finalise.sbatch"
            ]
        );
        assert_eq!(p.array_sbatch_args()[0], "--parsable");
        assert_eq!(
            p.task_log("41", 2),
            Path::new("/shared/sweeps/run1.slurm/logs/sweep-41_2.log")
        );
    }

    #[test]
    fn refuses_what_would_break_the_scripts() {
        let mk = |out: &str, tasks, sb: Vec<String>| {
            Plan::new(Path::new("/bin/f"), Path::new(out), tasks, vec![], sb, None)
        };
        assert!(matches!(
            mk("/a b", 2, vec![]),
            Err(SlurmError::BadPath { field: "--out", .. })
        ));
        assert!(matches!(
            mk("/a%b", 2, vec![]),
            Err(SlurmError::BadPath { .. })
        ));
        assert!(matches!(mk("/a", 0, vec![]), Err(SlurmError::NoTasks)));
        assert!(matches!(
            mk("/a", 2, vec!["--array=0-9".into()]),
            Err(SlurmError::BadSbatchArg { .. })
        ));
        assert!(matches!(
            mk("/a", 2, vec!["--dependency=after:3".into()]),
            Err(SlurmError::BadSbatchArg { .. })
        ));
    }

    #[test]
    fn adapter_maps_export_flapscape_adapter() {
        let mut p = plan();
        p.adapter_map = Some("localid".parse().unwrap());
        assert!(p
            .array_script()
            .contains("export FLAPSCAPE_ADAPTER=\"${SLURM_LOCALID:-0}\"\n"));
        p.adapter_map = Some("cycle:4".parse().unwrap());
        assert!(p
            .array_script()
            .contains("export FLAPSCAPE_ADAPTER=$(( SLURM_ARRAY_TASK_ID % 4 ))\n"));
        assert!(!p.finalise_script().contains("FLAPSCAPE_ADAPTER"));
        for bad in ["cycle:0", "cycle:", "cycle:-1", "rank", ""] {
            assert!(bad.parse::<AdapterMap>().is_err(), "{bad}");
        }
    }

    #[test]
    fn shell_quoting_survives_quotes() {
        assert_eq!(shell_quote("plain/path-1.json"), "plain/path-1.json");
        assert_eq!(shell_quote("it's"), r"'it'\''s'");
        assert_eq!(shell_quote(""), "''");
        assert_eq!(shell_quote("$HOME"), "'$HOME'");
    }

    #[test]
    fn parses_sbatch_and_scontrol_output() {
        assert_eq!(parse_parsable("sbatch", "42\n").unwrap(), "42");
        assert_eq!(parse_parsable("sbatch", "42;cluster\n").unwrap(), "42");
        assert!(parse_parsable("sbatch", "Submitted batch job 42").is_err());
        assert_eq!(parse_task_ids("3"), Some(vec![3]));
        assert_eq!(parse_task_ids("0-2"), Some(vec![0, 1, 2]));
        assert_eq!(parse_task_ids("1,4-6%2"), Some(vec![1, 4, 5, 6]));
        assert_eq!(parse_task_ids("0-6:3"), Some(vec![0, 3, 6]));
        assert_eq!(parse_task_ids("x"), None);
        let out = "JobId=7 ArrayJobId=5 ArrayTaskId=1-2 JobName=a JobState=PENDING Reason=Resources Dependency=(null) ExitCode=0:0\n\
                   JobId=6 ArrayJobId=5 ArrayTaskId=0 JobName=a JobState=FAILED Reason=NonZeroExitCode Dependency=(null) ExitCode=3:0\n";
        let r = parse_show_job(out);
        assert_eq!(r.len(), 2);
        assert_eq!(r[0].tasks, vec![1, 2]);
        assert_eq!(r[0].state, "PENDING");
        assert_eq!(r[1].state, "FAILED");
        assert_eq!(r[1].exit_code, "3:0");
        assert_eq!(r[1].reason, "NonZeroExitCode");
    }
}

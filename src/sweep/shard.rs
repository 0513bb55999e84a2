//! Which part of a sweep this process computes: `--shard I/N`, or a job
//! array's environment. The work units (chunks, rigid twins' chunks after
//! the sweep's) are dealt round-robin: shard I computes units I, I + N,
//! I + 2N, …
//!
//! * `--shard I/N` (0-based) wins over the environment.
//! * Slurm job arrays: `SLURM_ARRAY_TASK_ID`, `SLURM_ARRAY_TASK_MIN`
//!   (default 0), `SLURM_ARRAY_TASK_STEP` (default 1) and
//!   `SLURM_ARRAY_TASK_COUNT` (or `--shards N`): I = (ID − MIN) / STEP.
//! * Kubernetes Indexed Jobs: `JOB_COMPLETION_INDEX` = I with `--shards N`.

/// Shard `index` of `count` (0 ≤ index < count).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    /// True when work unit `unit` belongs to this shard.
    pub fn owns(&self, unit: u64) -> bool {
        unit % self.count == self.index
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// A shard that cannot be selected.
#[derive(Debug, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    #[error("--shard {0}: expected I/N with 0 ≤ I < N, e.g. --shard 0/4")]
    Syntax(String),
    #[error("{name} = {value}: expected a non-negative integer")]
    NotInteger { name: &'static str, value: String },
    #[error("shard index {index} is not below the shard count {count} ({from})")]
    OutOfRange {
        index: u64,
        count: u64,
        from: String,
    },
    #[error("{0}")]
    Env(String),
}

/// Parse `I/N`.
pub fn parse_shard(text: &str) -> Result<Shard, ShardError> {
    let bad = || ShardError::Syntax(text.to_string());
    let (i, n) = text.split_once('/').ok_or_else(bad)?;
    let index: u64 = i.trim().parse().map_err(|_| bad())?;
    let count: u64 = n.trim().parse().map_err(|_| bad())?;
    if count == 0 || index >= count {
        return Err(bad());
    }
    Ok(Shard { index, count })
}

/// The shard this process computes, or None for the whole sweep.
/// `shard`: `--shard I/N`; `shards`: `--shards N`; `env` looks up an
/// environment variable (`|k| std::env::var(k).ok()` in the CLI).
pub fn select(
    shard: Option<Shard>,
    shards: Option<u64>,
    env: &dyn Fn(&str) -> Option<String>,
) -> Result<Option<Shard>, ShardError> {
    if let Some(s) = shard {
        if let Some(n) = shards.filter(|&n| n != s.count) {
            return Err(ShardError::Env(format!(
                "--shard {s} and --shards {n} disagree on the shard count"
            )));
        }
        return Ok(Some(s));
    }
    let int = |name: &'static str| -> Result<Option<u64>, ShardError> {
        match env(name) {
            None => Ok(None),
            Some(v) if v.trim().is_empty() => Ok(None),
            Some(v) => v
                .trim()
                .parse::<u64>()
                .map(Some)
                .map_err(|_| ShardError::NotInteger { name, value: v }),
        }
    };
    if let Some(id) = int("SLURM_ARRAY_TASK_ID")? {
        let min = int("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        let step = int("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
        let count =
            match (shards, int("SLURM_ARRAY_TASK_COUNT")?) {
                (Some(n), _) => n,
                (None, Some(n)) => n,
                (None, None) => return Err(ShardError::Env(
                    "SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not; pass --shards N"
                        .into(),
                )),
            };
        if id < min || (id - min) % step != 0 {
            return Err(ShardError::Env(format!(
                "SLURM_ARRAY_TASK_ID = {id} is not MIN + k·STEP (MIN = {min}, STEP = {step})"
            )));
        }
        let index = (id - min) / step;
        if count == 0 || index >= count {
            return Err(ShardError::OutOfRange {
                index,
                count,
                from: format!(
                    "SLURM_ARRAY_TASK_ID = {id}, MIN = {min}, STEP = {step}, COUNT = {count}"
                ),
            });
        }
        return Ok(Some(Shard { index, count }));
    }
    if let Some(index) = int("JOB_COMPLETION_INDEX")? {
        let count = shards.ok_or_else(|| {
            ShardError::Env(
                "JOB_COMPLETION_INDEX is set: pass --shards N (the Job's completions)".into(),
            )
        })?;
        if count == 0 || index >= count {
            return Err(ShardError::OutOfRange {
                index,
                count,
                from: format!("JOB_COMPLETION_INDEX = {index}, --shards {count}"),
            });
        }
        return Ok(Some(Shard { index, count }));
    }
    if shards.is_some() {
        return Err(ShardError::Env(
            "--shards N needs --shard I/N, SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX".into(),
        ));
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| {
            vars.iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn explicit_shard_wins() {
        let e = env(&[("SLURM_ARRAY_TASK_ID", "7")]);
        let s = select(Some(parse_shard("2/3").unwrap()), None, &e).unwrap();
        assert_eq!(s, Some(Shard { index: 2, count: 3 }));
        assert!(parse_shard("3/3").is_err());
        assert!(parse_shard("1").is_err());
        assert!(parse_shard("0/0").is_err());
    }

    #[test]
    fn slurm_ids_need_not_start_at_zero() {
        let e = env(&[
            ("SLURM_ARRAY_TASK_ID", "15"),
            ("SLURM_ARRAY_TASK_MIN", "5"),
            ("SLURM_ARRAY_TASK_STEP", "5"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ]);
        assert_eq!(
            select(None, None, &e).unwrap(),
            Some(Shard { index: 2, count: 3 })
        );
        let off_step = env(&[
            ("SLURM_ARRAY_TASK_ID", "12"),
            ("SLURM_ARRAY_TASK_MIN", "5"),
            ("SLURM_ARRAY_TASK_STEP", "5"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ]);
        assert!(select(None, None, &off_step).is_err());
        let too_far = env(&[
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ]);
        assert!(matches!(
            select(None, None, &too_far),
            Err(ShardError::OutOfRange { .. })
        ));
    }

    #[test]
    fn kubernetes_index_needs_a_count() {
        let e = env(&[("JOB_COMPLETION_INDEX", "1")]);
        assert!(select(None, None, &e).is_err());
        assert_eq!(
            select(None, Some(4), &e).unwrap(),
            Some(Shard { index: 1, count: 4 })
        );
        assert_eq!(select(None, None, &env(&[])).unwrap(), None);
        let units: Vec<u64> = (0..10)
            .filter(|&u| Shard { index: 1, count: 4 }.owns(u))
            .collect();
        assert_eq!(units, vec![1, 5, 9]);
    }
}

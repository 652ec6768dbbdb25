//! Runs independent jobs across cores, with a progress bar, returning results in job
//! order (so output never depends on which thread finished first).

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use indicatif::{ProgressBar, ProgressStyle};

/// The default number of worker threads: the machine's cores.
pub fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Runs `work` on every job with `threads` workers; a failed job fails the whole run
/// with the first error (in job order).
pub fn run_all<J, R, E>(
    jobs: &[J],
    threads: usize,
    label: &str,
    work: impl Fn(&J) -> Result<R, E> + Sync,
) -> Result<Vec<R>, E>
where
    J: Sync,
    R: Send,
    E: Send,
{
    let bar = ProgressBar::new(jobs.len() as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix:>8} [{bar:40}] {pos}/{len} {elapsed_precise} (eta {eta})",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar.set_prefix(label.to_owned());
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<R, E>>>> =
        Mutex::new((0..jobs.len()).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..threads.clamp(1, jobs.len().max(1)) {
            scope.spawn(|| loop {
                let index = next.fetch_add(1, Ordering::Relaxed);
                let Some(job) = jobs.get(index) else { break };
                let result = work(job);
                results.lock().unwrap_or_else(|p| p.into_inner())[index] = Some(result);
                bar.inc(1);
            });
        }
    });
    bar.finish_and_clear();
    results
        .into_inner()
        .unwrap_or_else(|p| p.into_inner())
        .into_iter()
        .map(|r| r.expect("every job ran"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_back_in_job_order() {
        let jobs: Vec<u64> = (0..50).collect();
        let out: Result<Vec<u64>, String> = run_all(&jobs, 3, "test", |j| Ok(j * j));
        assert_eq!(out.unwrap(), jobs.iter().map(|j| j * j).collect::<Vec<_>>());
        let failed: Result<Vec<u64>, String> = run_all(&jobs, 2, "test", |j| {
            if *j >= 7 {
                Err(format!("job {j}"))
            } else {
                Ok(*j)
            }
        });
        assert_eq!(failed.unwrap_err(), "job 7");
    }
}

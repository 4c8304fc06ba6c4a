//! The threads of `bikeloop tune --jobs N`: the engine hands each round's candidate shapes
//! to a runner, and this one runs them at once. The estimator core starts no threads.

/// `job(0..count)` in order, on at most `jobs` threads that each take the next index not yet
/// taken (the tune's bisections differ in length); on this thread when `jobs` is at most 1
/// or there is one job. A panic in `job` is raised again here.
pub(super) fn in_parallel<R: Send>(
    count: usize,
    jobs: usize,
    job: &(dyn Fn(usize) -> R + Sync),
) -> Vec<R> {
    if jobs <= 1 || count <= 1 {
        return (0..count).map(job).collect();
    }
    let next = std::sync::atomic::AtomicUsize::new(0);
    let take = || next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let mut done: Vec<(usize, R)> = std::thread::scope(|scope| {
        let threads: Vec<_> = (0..jobs.min(count))
            .map(|_| {
                scope.spawn(|| {
                    std::iter::from_fn(|| {
                        let index = take();
                        (index < count).then(|| (index, job(index)))
                    })
                    .collect::<Vec<_>>()
                })
            })
            .collect();
        threads
            .into_iter()
            .flat_map(|thread| {
                thread
                    .join()
                    .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
            })
            .collect()
    });
    done.sort_by_key(|(index, _)| *index);
    done.into_iter().map(|(_, result)| result).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn in_parallel_returns_every_job_in_order() {
        // Jobs of uneven length, so that the threads finish out of order.
        let job = |index: usize| {
            std::thread::sleep(std::time::Duration::from_millis(
                ((7 - index % 7) * 2) as u64,
            ));
            index * 10
        };
        for jobs in [1, 2, 3, 20] {
            let expected: Vec<usize> = (0..15).map(|index| index * 10).collect();
            assert_eq!(in_parallel(15, jobs, &job), expected, "{jobs} jobs");
        }
        assert!(in_parallel(0, 2, &job).is_empty());
    }
}

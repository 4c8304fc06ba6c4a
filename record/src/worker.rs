//! A recorder on its own thread: the control loop hands each tick's data over and goes on,
//! and the thread does the recording work (buffering columns, building shapes, calling the
//! SDK). On two cores this keeps most of the cost of recording off the loop's wall time
//! (not all: on this project's VM work on one core slows the other by about 10%). The data
//! recorded is the same, since every row carries its sim time, not the time it was sent.
//!
//! Jobs run in the order they were submitted. They are handed over in batches (waking a
//! thread per tick costs more than the work it saves). The first job that fails stops the
//! thread; a later `submit` (or `finish`) returns that error.

use std::sync::mpsc::{SyncSender, sync_channel};
use std::thread::JoinHandle;

use anyhow::Context;

/// Jobs per batch handed to the thread (about 1 s of sim time at 50 Hz, one job a tick).
const BATCH_JOBS: usize = 50;
/// Batches waiting at most before `submit` blocks: a bound on memory if the recorder
/// falls behind.
const QUEUE_BATCHES: usize = 64;

type Job<R> = Box<dyn FnOnce(&mut R) -> anyhow::Result<()> + Send>;

/// Owns a recorder `R` on a thread of its own.
pub struct Worker<R: Send + 'static> {
    batches: Option<SyncSender<Vec<Job<R>>>>,
    pending: Vec<Job<R>>,
    thread: Option<JoinHandle<anyhow::Result<R>>>,
    /// Why the thread stopped, once a call has seen it: every later call says the same.
    failed: Option<String>,
}

impl<R: Send + 'static> Worker<R> {
    /// Moves `recorder` to a new thread named `name`.
    pub fn spawn(name: &str, mut recorder: R) -> anyhow::Result<Self> {
        let (batches, queue) = sync_channel::<Vec<Job<R>>>(QUEUE_BATCHES);
        let thread = std::thread::Builder::new()
            .name(name.to_owned())
            .spawn(move || {
                for batch in queue {
                    for job in batch {
                        job(&mut recorder)?;
                    }
                }
                Ok(recorder)
            })
            .with_context(|| format!("cannot start the recorder thread {name}"))?;
        Ok(Self {
            batches: Some(batches),
            pending: Vec::with_capacity(BATCH_JOBS),
            thread: Some(thread),
            failed: None,
        })
    }

    /// Queues `job`; returns the recorder's error if an earlier job failed.
    pub fn submit(
        &mut self,
        job: impl FnOnce(&mut R) -> anyhow::Result<()> + Send + 'static,
    ) -> anyhow::Result<()> {
        if let Some(why) = &self.failed {
            anyhow::bail!("{why}");
        }
        self.pending.push(Box::new(job));
        if self.pending.len() < BATCH_JOBS {
            return Ok(());
        }
        self.hand_over()
    }

    /// Waits for every job submitted and gives the recorder back.
    pub fn finish(mut self) -> anyhow::Result<R> {
        if let Some(why) = &self.failed {
            anyhow::bail!("{why}");
        }
        self.hand_over()?;
        self.batches = None;
        self.join()
    }

    /// Sends the pending jobs to the thread.
    fn hand_over(&mut self) -> anyhow::Result<()> {
        let batch = std::mem::replace(&mut self.pending, Vec::with_capacity(BATCH_JOBS));
        let sent = match &self.batches {
            Some(batches) => batches.send(batch).is_ok(),
            None => false,
        };
        if sent {
            return Ok(());
        }
        // The thread has stopped: it failed (or panicked). Report why, now and later.
        self.batches = None;
        let err = match self.join() {
            Ok(_) => anyhow::anyhow!("the recorder stopped (internal)"),
            Err(err) => err,
        };
        self.failed = Some(format!("{err:#}"));
        Err(err)
    }

    fn join(&mut self) -> anyhow::Result<R> {
        let thread = self
            .thread
            .take()
            .context("the recorder has already stopped (internal)")?;
        match thread.join() {
            Ok(result) => result,
            Err(payload) => {
                let what = payload
                    .downcast_ref::<&str>()
                    .map(|s| (*s).to_owned())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                anyhow::bail!("the recorder thread panicked (internal): {what}")
            }
        }
    }
}

impl<R: Send + 'static> Drop for Worker<R> {
    /// Dropped without `finish` (an error elsewhere): the queued jobs still run, but what
    /// they leave in the recorder's own buffers is lost with it (call `finish` and close
    /// the recorder to keep it).
    fn drop(&mut self) {
        if !self.pending.is_empty() {
            let _ = self.hand_over();
        }
        self.batches = None;
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jobs_run_in_order_and_the_recorder_comes_back() {
        let mut worker = Worker::spawn("test", Vec::new()).unwrap();
        for k in 0..100 {
            worker
                .submit(move |seen: &mut Vec<i32>| {
                    seen.push(k);
                    Ok(())
                })
                .unwrap();
        }
        assert_eq!(worker.finish().unwrap(), (0..100).collect::<Vec<_>>());
    }

    #[test]
    fn a_failed_job_is_reported_by_a_later_submit_or_by_finish() {
        let mut worker = Worker::spawn("test", 0_u32).unwrap();
        worker
            .submit(|_| anyhow::bail!("disk full at tick 7"))
            .unwrap();
        // The thread stops at the failure; sooner or later a submit sees it.
        let mut reported = None;
        for _ in 0..BATCH_JOBS * (QUEUE_BATCHES + 2) {
            if let Err(err) = worker.submit(|n| {
                *n += 1;
                Ok(())
            }) {
                reported = Some(err.to_string());
                break;
            }
        }
        assert_eq!(reported.as_deref(), Some("disk full at tick 7"));
        // Regression: finish used to answer "already stopped (internal)" here, hiding why.
        assert_eq!(
            worker.finish().unwrap_err().to_string(),
            "disk full at tick 7"
        );

        let mut worker = Worker::spawn("test", 0_u32).unwrap();
        worker.submit(|_| anyhow::bail!("bad row")).unwrap();
        assert_eq!(worker.finish().unwrap_err().to_string(), "bad row");
    }
}

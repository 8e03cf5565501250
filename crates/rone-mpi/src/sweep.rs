//! A sweep's runs over the ranks of a job: [`sweep`] on rank 0, `serve_sweep` (through
//! [`serve`](crate::serve)) on the others. Each run runs on one rank, on its own
//! threads; the runs not yet finished are handed out one at a time as ranks finish
//! theirs, so that long and short runs balance.

use crate::cluster::{MpiError, Peer, Voice, enlist, next_task};
use crate::transport::{POLL, Transport};
use crate::wire::{Order, Report, decode, encode};
use rone::config::Experiment;
use rone::sweep::{Shard, Sweep, SweepError, SweepReport, run_in};
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{RecvTimeoutError, channel};
use std::time::{Duration, Instant};

/// Why a sweep over ranks did not finish.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepRanksError {
    /// The sweep (or one of rank 0's own runs) failed, or it was stopped.
    #[error(transparent)]
    Sweep(#[from] SweepError),
    /// The ranks could not work together.
    #[error(transparent)]
    Mpi(#[from] MpiError),
    /// A run on another rank failed.
    #[error("run {name} (on rank {rank}): {why}")]
    Run {
        /// The rank.
        rank: usize,
        /// The run's folder name.
        name: String,
        /// Why.
        why: String,
    },
}

/// Runs every run of `sweep` not finished in `out` over the ranks of `transport` (this
/// being rank 0), `jobs` at a time on each; skips, resumes and reports as
/// [`Sweep::run`] does (with `redo_foreign`, a run folder of another experiment is moved
/// aside). `stop` (set by signals) starts no new run; a rank owing runs that says
/// nothing for `silence` ends the sweep. The other ranks then wait for
/// [`quit_all`](crate::quit_all).
pub fn sweep(
    transport: &dyn Transport,
    sweep: &Sweep,
    out: &Path,
    jobs: usize,
    redo_foreign: bool,
    stop: Option<&AtomicBool>,
    silence: Duration,
) -> Result<SweepReport, SweepRanksError> {
    let jobs = jobs.max(1);
    sweep.prepare(out)?;
    let pending = sweep.pending(out, Shard::WHOLE, redo_foreign)?;
    let order = Order::Sweep {
        out: out.to_path_buf(),
        jobs,
    };
    let peers = enlist(transport, &order, silence)?;
    let runs = &pending.runs;
    let mut report = pending.report.clone();
    let stopped = || stop.is_some_and(|s| s.load(Ordering::SeqCst));
    let (to_local, local_queue) = channel::<usize>();
    let local_queue = Mutex::new(local_queue);
    let (local_done, local_results) = channel();
    let mut outcome = Outcome::default();
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            let (local_queue, local_done) = (&local_queue, local_done.clone());
            scope.spawn(move || {
                while let Some(index) = next_task(local_queue) {
                    let result = sweep.run_one(out, index, stop);
                    if local_done.send((index, result)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(local_done);
        let mut next = 0;
        let mut local_owed = 0;
        let mut owed = vec![0usize; peers.len()];
        let mut heard = vec![Instant::now(); peers.len()];
        let hand_out = |peer: &Peer, index: usize| {
            let (sweep_run, experiment) = &sweep.runs[index];
            let order = Order::SweepRun {
                index,
                name: sweep_run.name.clone(),
                experiment: experiment.to_toml(),
            };
            transport.send(peer.rank, &encode(&order));
        };
        loop {
            let halted = stopped() || outcome.halted();
            if !halted {
                while local_owed < jobs && next < runs.len() {
                    to_local
                        .send(runs[next])
                        .expect("rank 0's threads wait for runs");
                    local_owed += 1;
                    next += 1;
                }
                for (peer, owed) in peers.iter().zip(&mut owed) {
                    while *owed < peer.threads && next < runs.len() {
                        hand_out(peer, runs[next]);
                        *owed += 1;
                        next += 1;
                    }
                }
            }
            if local_owed == 0 && owed.iter().all(|&o| o == 0) && (halted || next == runs.len()) {
                break;
            }
            while let Some((rank, bytes)) = transport.try_receive() {
                let Some(peer) = rank.checked_sub(1).filter(|&p| p < peers.len()) else {
                    continue;
                };
                heard[peer] = Instant::now();
                match decode(&bytes, rank) {
                    Ok(Report::RunDone {
                        index,
                        error,
                        stopped,
                        outcome: done,
                    }) => {
                        owed[peer] = owed[peer].saturating_sub(1);
                        if let Some(done) = done {
                            report.count(done);
                        }
                        if stopped {
                            outcome.record(
                                index,
                                SweepError::Stopped {
                                    folder: out.to_path_buf(),
                                }
                                .into(),
                            );
                        } else if let Some(why) = error {
                            let name = sweep.runs[index.min(sweep.runs.len() - 1)].0.name.clone();
                            outcome.record(index, SweepRanksError::Run { rank, name, why });
                        }
                    }
                    Ok(Report::Alive) => {}
                    Ok(other) => outcome.record(
                        usize::MAX,
                        MpiError::protocol(format!("rank {rank} sent {other:?} during a sweep"))
                            .into(),
                    ),
                    Err(why) => outcome.record(usize::MAX, MpiError::from(why).into()),
                }
            }
            match local_results.recv_timeout(POLL * 100) {
                Ok((index, result)) => {
                    local_owed -= 1;
                    match result {
                        Ok(o) => report.count(o),
                        Err(e) => outcome.record(index, e.into()),
                    }
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => std::thread::sleep(POLL),
            }
            if let Some(peer) =
                (0..peers.len()).find(|&p| owed[p] > 0 && heard[p].elapsed() > silence)
            {
                drop(to_local);
                return Err(SweepRanksError::Mpi(MpiError::Silent {
                    rank: peers[peer].rank,
                    seconds: silence.as_secs(),
                }));
            }
        }
        drop(to_local);
        Ok(())
    })?;
    if let Some((_, error)) = outcome.first_error {
        return Err(error);
    }
    if outcome.stopped || stopped() {
        return Err(SweepError::Stopped {
            folder: out.to_path_buf(),
        }
        .into());
    }
    Ok(report)
}

/// How the runs handed out ended: the error of the earliest run that failed, and
/// whether any stopped on a signal.
#[derive(Debug, Default)]
struct Outcome {
    first_error: Option<(usize, SweepRanksError)>,
    stopped: bool,
}

impl Outcome {
    /// Notes that run `index` ended with `error`.
    fn record(&mut self, index: usize, error: SweepRanksError) {
        if matches!(error, SweepRanksError::Sweep(SweepError::Stopped { .. })) {
            self.stopped = true;
        } else if self.first_error.as_ref().is_none_or(|(i, _)| index < *i) {
            self.first_error = Some((index, error));
        }
    }

    /// Whether no more runs should start.
    fn halted(&self) -> bool {
        self.stopped || self.first_error.is_some()
    }
}

/// Runs the runs of a sweep rank 0 hands out, `jobs` at a time, until it says to end.
pub(crate) fn serve_sweep(
    transport: &dyn Transport,
    out: &Path,
    jobs: usize,
    stop: Option<&AtomicBool>,
) -> Result<(), MpiError> {
    let jobs = jobs.max(1);
    transport.send(0, &encode(&Report::Ready { threads: jobs }));
    let (to_threads, queue) = channel::<(usize, String, String)>();
    let queue = Mutex::new(queue);
    let (ran, results) = channel();
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            let (queue, ran) = (&queue, ran.clone());
            scope.spawn(move || {
                while let Some((index, name, experiment)) = next_task(queue) {
                    let result = Experiment::load(&experiment, &name, &[])
                        .map_err(|e| SweepError::Run {
                            name: name.clone(),
                            source: e.into(),
                        })
                        .and_then(|experiment| run_in(out, &name, &experiment, stop));
                    if ran.send((index, result)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(ran);
        let mut busy = 0usize;
        let mut voice = Voice::new(transport);
        let result = 'serve: loop {
            while let Some((rank, bytes)) = transport.try_receive() {
                match decode(&bytes, rank) {
                    Ok(Order::SweepRun {
                        index,
                        name,
                        experiment,
                    }) => {
                        to_threads
                            .send((index, name, experiment))
                            .expect("the threads wait for runs");
                        busy += 1;
                    }
                    Ok(Order::Quit) => break 'serve Ok(()),
                    Ok(other) => {
                        break 'serve Err(MpiError::protocol(format!(
                            "rank {rank} sent {other:?} during a sweep"
                        )));
                    }
                    Err(why) => break 'serve Err(MpiError::from(why)),
                }
            }
            match results.recv_timeout(POLL * 100) {
                Ok((index, result)) => {
                    busy -= 1;
                    let report = Report::RunDone {
                        index,
                        stopped: matches!(result, Err(SweepError::Stopped { .. })),
                        outcome: result.as_ref().ok().copied(),
                        error: result.err().map(|e| e.to_string()),
                    };
                    voice.say(&report);
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => std::thread::sleep(POLL),
            }
            voice.keep_alive(busy > 0);
        };
        drop(to_threads);
        result
    })
}

//! One run's episodes over every rank: [`Cluster`] on rank 0, [`serve`] on the others.

use crate::sweep::serve_sweep;
use crate::transport::{POLL, Transport, next_result};
use crate::wire::{DecodeError, HEARTBEAT, Matrices, Order, Report, WireGenotype, decode, encode};
use rone::config::Experiment;
use rone::eval::{Episodes, EvaluationError, Returns, block_size};
use rone::problems::{Candidate, EpisodeError, Problem};
use rone::search::{Encoding, Genotype};
use rone::variation::Conditions;
use std::cell::{Cell, RefCell};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Why the ranks of a job could not work together.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MpiError {
    /// A rank could not take the work.
    #[error("rank {rank}: {why}")]
    Refused {
        /// The rank.
        rank: usize,
        /// Why.
        why: String,
    },
    /// A rank owing work said nothing for too long.
    #[error(
        "rank {rank} has not answered for {seconds} s (a rank that died, hangs or lost its node)"
    )]
    Silent {
        /// The rank.
        rank: usize,
        /// The silence limit.
        seconds: u64,
    },
    /// A rank broke the protocol.
    #[error("{what}")]
    Protocol {
        /// What it sent or did.
        what: String,
    },
}

impl MpiError {
    /// The error of a rank that broke the protocol by `what`.
    pub(crate) fn protocol(what: impl Into<String>) -> Self {
        MpiError::Protocol { what: what.into() }
    }
}

impl From<DecodeError> for MpiError {
    fn from(e: DecodeError) -> Self {
        MpiError::protocol(e.to_string())
    }
}

/// The messages rank 0 sent and received, in bytes, and the matrices it spread.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Traffic {
    /// Bytes sent to other ranks.
    pub sent: u64,
    /// Bytes received from them.
    pub received: u64,
    /// Matrices of episodes evaluated.
    pub jobs: u64,
}

/// Another rank, as rank 0 sees it.
#[derive(Debug)]
pub(crate) struct Peer {
    /// Its rank.
    pub rank: usize,
    /// Blocks (or runs) it works on at once.
    pub threads: usize,
}

/// Tells the other ranks of `transport` to end: what rank 0 does, once, when its run or
/// sweep is over, or when it ends before it gives them work.
pub fn quit_all(transport: &dyn Transport) {
    let quit = encode(&Order::Quit);
    for rank in 1..transport.size() {
        transport.send(rank, &quit);
    }
}

/// Sends `order` to every other rank and waits for each one's `Ready`, or says which
/// refused or said nothing for `silence`.
pub(crate) fn enlist(
    transport: &dyn Transport,
    order: &Order,
    silence: Duration,
) -> Result<Vec<Peer>, MpiError> {
    let bytes = encode(order);
    let size = transport.size();
    for rank in 1..size {
        transport.send(rank, &bytes);
    }
    let mut threads = vec![None; size];
    let asked = Instant::now();
    let mut last_heard = vec![asked; size];
    while threads[1..].iter().any(Option::is_none) {
        let Some((rank, bytes)) = transport.try_receive() else {
            if let Some(rank) =
                (1..size).find(|&r| threads[r].is_none() && last_heard[r].elapsed() > silence)
            {
                return Err(MpiError::Silent {
                    rank,
                    seconds: silence.as_secs(),
                });
            }
            std::thread::sleep(POLL);
            continue;
        };
        last_heard[rank] = Instant::now();
        match decode(&bytes, rank).map_err(MpiError::from)? {
            Report::Ready { threads: t } => threads[rank] = Some(t.max(1)),
            Report::Refused { why } => return Err(MpiError::Refused { rank, why }),
            Report::Alive => {}
            other => {
                return Err(MpiError::protocol(format!(
                    "rank {rank} answered {other:?} to being enlisted"
                )));
            }
        }
    }
    Ok((1..size)
        .map(|rank| Peer {
            rank,
            threads: threads[rank].expect("every rank answered"),
        })
        .collect())
}

/// Where a block of a matrix lies: blocks of `block_size` episodes of one genome,
/// numbered row by row.
#[derive(Clone, Copy, Debug)]
struct Plan {
    block_size: usize,
    per_genome: usize,
    columns: usize,
    genomes: usize,
}

impl Plan {
    fn new(block_size: usize, genomes: usize, columns: usize) -> Self {
        Plan {
            block_size,
            per_genome: columns.div_ceil(block_size),
            columns,
            genomes,
        }
    }

    fn blocks(&self) -> usize {
        self.genomes * self.per_genome
    }

    /// The genome of `block`, and its first condition and number of episodes; `None`
    /// for a block number past the end.
    fn block(&self, block: usize) -> Option<(usize, usize, usize)> {
        (block < self.blocks()).then(|| {
            let (genome, start) = (
                block / self.per_genome,
                (block % self.per_genome) * self.block_size,
            );
            (genome, start, self.block_size.min(self.columns - start))
        })
    }

    /// The block's place in the score matrix.
    fn slots(&self, block: usize) -> std::ops::Range<usize> {
        let (genome, start, len) = self.block(block).expect("a block of the plan");
        let first = genome * self.columns + start;
        first..first + len
    }
}

/// Which blocks of a matrix are handed out, and to whom. Rank 0's threads take one
/// block at a time (they are a channel away); another rank gets a chunk whenever what it
/// holds is down to what its threads are on: a share of what is left in proportion to
/// its threads (half of it, over every thread of the job: guided self-scheduling), so
/// that large chunks cover the time a message takes early on and single blocks balance
/// the end; and refilled while it still holds one block more than its threads are on,
/// so that it never waits.
#[derive(Debug)]
struct Handout {
    next: usize,
    total: usize,
    all_threads: usize,
    owed: Vec<usize>,
    local_owed: usize,
}

impl Handout {
    /// The blocks to hand to peer `index`, with `threads` threads, if it is due some.
    fn refill(&mut self, index: usize, threads: usize) -> Option<std::ops::Range<usize>> {
        let left = self.total - self.next;
        if left == 0 || self.owed[index] > threads {
            return None;
        }
        let chunk = (left * threads).div_ceil(2 * self.all_threads).min(left);
        let blocks = self.next..self.next + chunk;
        self.next += chunk;
        self.owed[index] += chunk;
        Some(blocks)
    }
}

/// The scores of `block` of a matrix.
fn score_block(
    problem: &dyn Problem,
    encoding: &Encoding,
    population: &[Genotype],
    conditions: &[Conditions],
    plan: &Plan,
    block: usize,
) -> Result<Vec<f64>, EpisodeError> {
    let (genome, start, len) = plan.block(block).expect("a block of the plan");
    let mut scores = vec![0.0; len];
    let candidate = Candidate {
        encoding,
        genotype: &population[genome],
    };
    problem.score(candidate, &conditions[start..start + len], &mut scores)?;
    Ok(scores)
}

/// What a rank other than 0 tells rank 0, and when it last did: a rank at work says it
/// is alive every [`HEARTBEAT`] it has said nothing else.
pub(crate) struct Voice<'a> {
    transport: &'a dyn Transport,
    said: Instant,
}

impl<'a> Voice<'a> {
    pub(crate) fn new(transport: &'a dyn Transport) -> Self {
        Voice {
            transport,
            said: Instant::now(),
        }
    }

    /// Tells rank 0 `report`.
    pub(crate) fn say(&mut self, report: &Report) {
        self.transport.send(0, &encode(report));
        self.said = Instant::now();
    }

    /// Says it is alive if it is `busy` and has said nothing for a heartbeat.
    pub(crate) fn keep_alive(&mut self, busy: bool) {
        if busy && self.said.elapsed() >= HEARTBEAT {
            self.say(&Report::Alive);
        }
    }
}

/// The next task of a queue shared by a rank's threads, or `None` once it is closed.
pub(crate) fn next_task<T>(queue: &Mutex<Receiver<T>>) -> Option<T> {
    queue
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .recv()
        .ok()
}

/// The episodes of a run over every rank of a job, seen from rank 0, which evaluates
/// its share on its own threads. When the run is over, [`quit_all`] ends the others.
pub struct Cluster<'a> {
    transport: &'a dyn Transport,
    peers: Vec<Peer>,
    threads: usize,
    pool: rayon::ThreadPool,
    matrices: RefCell<Matrices>,
    stop: Option<&'a AtomicBool>,
    silence: Duration,
    traffic: Cell<Traffic>,
}

impl std::fmt::Debug for Cluster<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Cluster")
            .field("peers", &self.peers)
            .field("threads", &self.threads)
            .field("traffic", &self.traffic.get())
            .finish()
    }
}

impl<'a> Cluster<'a> {
    /// Enlists every other rank of `transport` for the run of `experiment`, each
    /// building its problem and checking it can run episodes; `stop`, when set, ends a
    /// generation midway; a rank owing work that says nothing for `silence` is lost.
    pub fn start(
        transport: &'a dyn Transport,
        experiment: &Experiment,
        stop: Option<&'a AtomicBool>,
        silence: Duration,
    ) -> Result<Self, MpiError> {
        let order = Order::Run {
            experiment: experiment.to_toml(),
        };
        let threads = experiment.threads.max(1);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| MpiError::Refused {
                rank: 0,
                why: format!("cannot start {threads} evaluation threads: {e}"),
            })?;
        let peers = enlist(transport, &order, silence)?;
        Ok(Cluster {
            transport,
            peers,
            threads,
            pool,
            matrices: RefCell::default(),
            stop,
            silence,
            traffic: Cell::new(Traffic::default()),
        })
    }

    /// What rank 0 has sent and received so far.
    pub fn traffic(&self) -> Traffic {
        self.traffic.get()
    }

    fn send(&self, rank: usize, bytes: &[u8]) {
        self.transport.send(rank, bytes);
        let mut traffic = self.traffic.get();
        traffic.sent += bytes.len() as u64;
        self.traffic.set(traffic);
    }

    fn hand_out(&self, peer: usize, job: u64, blocks: std::ops::Range<usize>) {
        let order = Order::Blocks {
            job,
            blocks: blocks.collect(),
        };
        self.send(self.peers[peer].rank, &encode(&order));
    }
}

impl Episodes for Cluster<'_> {
    fn evaluate(
        &self,
        problem: &dyn Problem,
        encoding: &Encoding,
        population: &[Genotype],
        conditions: &[Conditions],
    ) -> Result<Returns, EvaluationError> {
        let (genomes, columns) = (population.len(), conditions.len());
        let mut scores = vec![f64::NAN; genomes * columns];
        if genomes == 0 || columns == 0 {
            return Ok(Returns::from_scores(columns, scores));
        }
        let all_threads = self.threads();
        let plan = Plan::new(
            block_size(problem.block_size(), genomes, columns, all_threads),
            genomes,
            columns,
        );
        let mut traffic = self.traffic.get();
        traffic.jobs += 1;
        self.traffic.set(traffic);
        let job = traffic.jobs;
        let order = encode(&Order::Job {
            job,
            population: population.iter().map(WireGenotype::from).collect(),
            conditions: self.matrices.borrow_mut().send(conditions),
            block_size: plan.block_size,
        });
        for peer in &self.peers {
            self.send(peer.rank, &order);
        }
        let total = plan.blocks();
        let (to_local, local_queue) = channel::<usize>();
        let local_queue = Mutex::new(local_queue);
        let (local_done, local_results) = channel();
        self.pool.in_place_scope(|scope| {
            for _ in 0..self.threads {
                let local_done = local_done.clone();
                let local_queue = &local_queue;
                scope.spawn(move |_| {
                    while let Some(block) = next_task(local_queue) {
                        let scores =
                            score_block(problem, encoding, population, conditions, &plan, block);
                        if local_done.send((block, scores)).is_err() {
                            break;
                        }
                    }
                });
            }
            drop(local_done);
            let mut handout = Handout {
                next: 0,
                total,
                all_threads,
                owed: vec![0; self.peers.len()],
                local_owed: 0,
            };
            let mut heard = vec![Instant::now(); self.peers.len()];
            let mut last_message = Instant::now();
            let mut done = 0;
            let result = 'generation: loop {
                while handout.local_owed < self.threads && handout.next < total {
                    to_local
                        .send(handout.next)
                        .expect("rank 0's threads wait for work");
                    handout.next += 1;
                    handout.local_owed += 1;
                }
                for (index, peer) in self.peers.iter().enumerate() {
                    if let Some(blocks) = handout.refill(index, peer.threads) {
                        self.hand_out(index, job, blocks);
                    }
                }
                if done == total {
                    break Ok(());
                }
                while let Some((rank, bytes)) = self.transport.try_receive() {
                    last_message = Instant::now();
                    let mut traffic = self.traffic.get();
                    traffic.received += bytes.len() as u64;
                    self.traffic.set(traffic);
                    let Some(peer) = rank.checked_sub(1).filter(|&p| p < self.peers.len()) else {
                        break 'generation Err(EvaluationError::Lost { why: format!(
                            "a message from rank {rank}, which is not a rank of this job"
                        ) });
                    };
                    heard[peer] = last_message;
                    let report = match decode(&bytes, rank) {
                        Ok(report) => report,
                        Err(why) => break 'generation Err(EvaluationError::Lost { why: why.to_string() }),
                    };
                    match report {
                        Report::Scores {
                            job: j,
                            block,
                            scores: got,
                        } if j == job => {
                            let fits =
                                plan.block(block).is_some_and(|(_, _, len)| len == got.len());
                            if !fits || handout.owed[peer] == 0 {
                                break 'generation Err(EvaluationError::Lost { why: format!(
                                    "rank {rank} sent {} scores for block {block}, which it was not owing",
                                    got.len()
                                ) });
                            }
                            scores[plan.slots(block)].copy_from_slice(&got);
                            done += 1;
                            handout.owed[peer] -= 1;
                        }
                        Report::Failed { job: j, why, .. } if j == job => {
                            break 'generation Err(EvaluationError::Episode(EpisodeError::new(
                                format!("rank {rank}: {why}"),
                            )));
                        }
                        // Alive, or the last words of an earlier, abandoned matrix.
                        Report::Alive | Report::Scores { .. } | Report::Failed { .. } => {}
                        other => {
                            break 'generation Err(EvaluationError::Lost { why: format!(
                                "rank {rank} sent {other:?} in the middle of a generation"
                            ) });
                        }
                    }
                }
                match next_result(&local_results, handout.local_owed, self.threads, last_message)
                {
                    Ok((block, Ok(got))) => {
                        scores[plan.slots(block)].copy_from_slice(&got);
                        done += 1;
                        handout.local_owed -= 1;
                    }
                    Ok((_, Err(e))) => break Err(EvaluationError::Episode(e)),
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => std::thread::sleep(POLL),
                }
                if self.stop.is_some_and(|s| s.load(Ordering::SeqCst)) {
                    break Err(EvaluationError::Lost { why: "stopped by a signal in the middle of a generation (under mpirun, often \
                         because another rank ended: see mpirun's message)"
                            .into(), });
                }
                if let Some(peer) = (0..self.peers.len())
                    .find(|&p| handout.owed[p] > 0 && heard[p].elapsed() > self.silence)
                {
                    break Err(EvaluationError::Lost { why: MpiError::Silent {
                            rank: self.peers[peer].rank,
                            seconds: self.silence.as_secs(),
                        }
                        .to_string(), });
                }
            };
            // Rank 0's threads end after the block each is on.
            drop(to_local);
            result
        })?;
        Ok(Returns::from_scores(columns, scores))
    }

    fn can_lose_work(&self) -> bool {
        true
    }

    fn threads(&self) -> usize {
        self.threads + self.peers.iter().map(|p| p.threads).sum::<usize>()
    }
}

/// A matrix a rank other than 0 works on.
struct Job {
    job: u64,
    population: Vec<Genotype>,
    conditions: Arc<Vec<Conditions>>,
    plan: Plan,
}

/// The work of a rank other than 0, until rank 0 says to end: the episodes of a run
/// ([`Cluster`]) or the runs of a sweep ([`crate::sweep::sweep`]). `stop` is this
/// process's stop flag (set by signals), which a sweep's runs obey.
pub fn serve(transport: &dyn Transport, stop: Option<&AtomicBool>) -> Result<(), MpiError> {
    let (rank, order) = wait_for_order(transport)?;
    match order {
        Order::Run { experiment } => serve_run(transport, &experiment),
        Order::Sweep { out, jobs } => serve_sweep(transport, &out, jobs, stop),
        Order::Quit => Ok(()),
        other => Err(MpiError::protocol(format!(
            "rank {rank} sent {other:?} before any work"
        ))),
    }
}

/// The next order from rank 0, waited for.
fn wait_for_order(transport: &dyn Transport) -> Result<(usize, Order), MpiError> {
    loop {
        match transport.try_receive() {
            Some((rank, bytes)) => {
                return Ok((rank, decode(&bytes, rank).map_err(MpiError::from)?));
            }
            None => std::thread::sleep(POLL),
        }
    }
}

/// Tells rank 0 this rank cannot take the work, and waits for it to end the job.
pub(crate) fn refuse(transport: &dyn Transport, why: String) -> Result<(), MpiError> {
    transport.send(0, &encode(&Report::Refused { why }));
    loop {
        if let (_, Order::Quit) = wait_for_order(transport)? {
            return Ok(());
        }
    }
}

/// Scores the blocks rank 0 hands out for one run, until it says to end.
fn serve_run(transport: &dyn Transport, experiment: &str) -> Result<(), MpiError> {
    let experiment = match Experiment::load(experiment, "the experiment rank 0 sent", &[]) {
        Ok(experiment) => experiment,
        Err(e) => return refuse(transport, e.to_string()),
    };
    let problem = experiment.file.problem.build();
    if let Err(e) = problem.check() {
        return refuse(transport, e.to_string());
    }
    let problem = problem.as_ref();
    let encoding = &experiment.encoding;
    let threads = experiment.threads.max(1);
    transport.send(0, &encode(&Report::Ready { threads }));
    let (to_threads, queue) = channel::<(Arc<Job>, usize)>();
    let queue = Mutex::new(queue);
    let (scored, results) = channel();
    std::thread::scope(|scope| {
        for _ in 0..threads {
            let (queue, scored) = (&queue, scored.clone());
            scope.spawn(move || {
                while let Some((job, block)) = next_task(queue) {
                    let scores = score_block(
                        problem,
                        encoding,
                        &job.population,
                        &job.conditions,
                        &job.plan,
                        block,
                    );
                    if scored.send((job.job, block, scores)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(scored);
        let mut current: Option<Arc<Job>> = None;
        let mut matrices = Matrices::default();
        let mut busy = 0usize;
        let mut voice = Voice::new(transport);
        let mut active = Instant::now();
        let result = 'serve: loop {
            while let Some((rank, bytes)) = transport.try_receive() {
                active = Instant::now();
                let order = match decode(&bytes, rank) {
                    Ok(order) => order,
                    Err(why) => break 'serve Err(MpiError::from(why)),
                };
                match order {
                    Order::Job {
                        job,
                        population,
                        conditions,
                        block_size,
                    } => {
                        let Some(conditions) = matrices.receive(conditions) else {
                            break 'serve Err(MpiError::protocol(format!(
                                "rank {rank} referred to conditions it never sent"
                            )));
                        };
                        let plan = Plan::new(block_size.max(1), population.len(), conditions.len());
                        current = Some(Arc::new(Job {
                            job,
                            population: population.into_iter().map(Genotype::from).collect(),
                            conditions,
                            plan,
                        }));
                    }
                    Order::Blocks { job, blocks } => {
                        let Some(current) = current.as_ref().filter(|c| c.job == job) else {
                            break 'serve Err(MpiError::protocol(format!(
                                "rank {rank} handed out blocks of job {job}, which it never sent"
                            )));
                        };
                        for block in blocks {
                            if current.plan.block(block).is_none() {
                                break 'serve Err(MpiError::protocol(format!(
                                    "rank {rank} handed out block {block} of a job of {}",
                                    current.plan.blocks()
                                )));
                            }
                            to_threads
                                .send((Arc::clone(current), block))
                                .expect("the threads wait for work");
                            busy += 1;
                        }
                    }
                    Order::Quit => break 'serve Ok(()),
                    other => {
                        break 'serve Err(MpiError::protocol(format!(
                            "rank {rank} sent {other:?} in the middle of a run"
                        )));
                    }
                }
            }
            match next_result(&results, busy, threads, active) {
                Ok((job, block, scores)) => {
                    busy -= 1;
                    let report = match scores {
                        Ok(scores) => Report::Scores { job, block, scores },
                        Err(e) => Report::Failed {
                            job,
                            block,
                            why: e.to_string(),
                        },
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

//! How ranks exchange messages: byte strings between numbered ranks, rank 0 leading.
//!
//! [`Transport`] is all the protocol needs: send to a rank, and look (without waiting)
//! for a message from any. [`Local`] carries it over in-process channels, one per rank,
//! for the tests; `Mpi` (the `mpi` feature) over MPI point-to-point messages through
//! rsmpi, whose sends never wait.

use std::sync::Mutex;
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, TryRecvError, channel};
use std::time::Duration;

/// Messages between the ranks of a job.
pub trait Transport {
    /// This process's rank, from 0.
    fn rank(&self) -> usize;
    /// The number of ranks.
    fn size(&self) -> usize;
    /// Sends `bytes` to rank `to`.
    fn send(&self, to: usize, bytes: &[u8]);
    /// A message from any rank, with its sender, if one has arrived.
    fn try_receive(&self) -> Option<(usize, Vec<u8>)>;
}

/// How long a rank with nothing to do sleeps between looks for messages: short, so a
/// generation starts at once, and a sleep rather than MPI's busy wait, so that a rank
/// does not take the core its evaluation threads need.
pub const POLL: Duration = Duration::from_micros(100);

/// How long a rank whose threads are all at work waits for one of them before it looks
/// for messages again: long, since every wake-up takes the core from them, and the work
/// it holds in hand covers the wait.
pub const BUSY_POLL: Duration = Duration::from_millis(1);

/// How long a rank with idle threads keeps looking for work without sleeping, after the
/// last message: the gaps within and between generations, so that a generation's blocks
/// are picked up at once; after that it sleeps between looks.
pub const SPIN: Duration = Duration::from_millis(10);

/// The next of `results` (from this rank's threads), if one comes before the caller
/// should look for messages again: when all of `threads` are `busy`, within
/// [`BUSY_POLL`]; when some are idle (a core is free), at once if a message came within
/// [`SPIN`] (the caller looks again without sleeping, yielding the core, so that work is
/// picked up as soon as it arrives), else within [`POLL`].
pub(crate) fn next_result<T>(
    results: &Receiver<T>,
    busy: usize,
    threads: usize,
    last_message: std::time::Instant,
) -> Result<T, RecvTimeoutError> {
    if busy >= threads {
        results.recv_timeout(BUSY_POLL)
    } else if last_message.elapsed() < SPIN {
        std::thread::yield_now();
        results.try_recv().map_err(|e| match e {
            TryRecvError::Empty => RecvTimeoutError::Timeout,
            TryRecvError::Disconnected => RecvTimeoutError::Disconnected,
        })
    } else {
        results.recv_timeout(POLL)
    }
}

/// One rank of a job whose ranks are threads of this process.
#[derive(Debug)]
pub struct Local {
    rank: usize,
    inbox: Mutex<Receiver<(usize, Vec<u8>)>>,
    outboxes: Vec<Sender<(usize, Vec<u8>)>>,
}

impl Local {
    /// The `size` ranks of one job.
    pub fn job(size: usize) -> Vec<Local> {
        let (outboxes, inboxes): (Vec<_>, Vec<_>) = (0..size).map(|_| channel()).unzip();
        inboxes
            .into_iter()
            .enumerate()
            .map(|(rank, inbox)| Local {
                rank,
                inbox: Mutex::new(inbox),
                outboxes: outboxes.clone(),
            })
            .collect()
    }
}

impl Transport for Local {
    fn rank(&self) -> usize {
        self.rank
    }

    fn size(&self) -> usize {
        self.outboxes.len()
    }

    fn send(&self, to: usize, bytes: &[u8]) {
        // A rank that has ended no longer listens; what it is sent is of no use to it.
        let _ = self.outboxes[to].send((self.rank, bytes.to_vec()));
    }

    fn try_receive(&self) -> Option<(usize, Vec<u8>)> {
        self.inbox
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .try_recv()
            .ok()
    }
}

#[cfg(feature = "mpi")]
pub use self::mpi_transport::{AlreadyInitialized, Mpi};

#[cfg(feature = "mpi")]
mod mpi_transport {
    use super::Transport;
    use mpi::point_to_point::{Destination, MatchedReceiveVec, Source};
    use mpi::request::{Request, StaticScope};
    use mpi::topology::{Communicator, SimpleCommunicator};
    use mpi::{Rank, Threading};
    use std::cell::RefCell;
    use std::time::{Duration, Instant};

    /// A message on its way: MPI owns its bytes until the send completes.
    struct Sending {
        request: Request<'static, [u8], StaticScope>,
        bytes: *mut [u8],
    }

    /// The ranks of an MPI job (`MPI_COMM_WORLD`), only this process's main thread
    /// calling MPI (`MPI_THREAD_FUNNELED`). Sends never wait (`MPI_Isend`): a large
    /// message to a rank that died or hangs would otherwise block rank 0 for good, out
    /// of reach of its silence limit and its signals.
    pub struct Mpi {
        world: SimpleCommunicator,
        sending: RefCell<Vec<Sending>>,
        // Finalizes MPI when dropped, after the communicator.
        _universe: mpi::environment::Universe,
    }

    impl std::fmt::Debug for Mpi {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.debug_struct("Mpi")
                .field("rank", &self.rank())
                .field("size", &self.size())
                .field("sending", &self.sending.borrow().len())
                .finish()
        }
    }

    /// MPI was initialized before in this process, which it allows only once.
    #[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
    #[error("MPI is already initialized")]
    pub struct AlreadyInitialized;

    impl Mpi {
        /// Initializes MPI, unless this process already has.
        pub fn init() -> Result<Self, AlreadyInitialized> {
            let (universe, _) =
                mpi::initialize_with_threading(Threading::Funneled).ok_or(AlreadyInitialized)?;
            Ok(Mpi {
                world: universe.world(),
                sending: RefCell::new(Vec::new()),
                _universe: universe,
            })
        }

        /// Ends every rank of the job at once (`MPI_Abort`), with exit status `code`.
        pub fn abort(&self, code: i32) -> ! {
            self.world.abort(code)
        }

        /// Waits up to `limit` for every message sent to be delivered, so that MPI can
        /// end normally; `false` if some were not (their rank is gone: abort instead).
        pub fn flush(&self, limit: Duration) -> bool {
            let started = Instant::now();
            while !self.progress() {
                if started.elapsed() > limit {
                    return false;
                }
                std::thread::sleep(super::POLL);
            }
            true
        }

        /// Completes the sends that are done, freeing their bytes; whether none is left.
        fn progress(&self) -> bool {
            let mut sending = self.sending.borrow_mut();
            let pending = std::mem::take(&mut *sending);
            for message in pending {
                match message.request.test() {
                    Ok(_) => {
                        // SAFETY: the bytes were leaked from a box for this send alone,
                        // which MPI has completed: nothing refers to them any more.
                        drop(unsafe { Box::from_raw(message.bytes) });
                    }
                    Err(request) => sending.push(Sending {
                        request,
                        bytes: message.bytes,
                    }),
                }
            }
            sending.is_empty()
        }
    }

    impl Transport for Mpi {
        fn rank(&self) -> usize {
            self.world.rank() as usize
        }

        fn size(&self) -> usize {
            self.world.size() as usize
        }

        fn send(&self, to: usize, bytes: &[u8]) {
            self.progress();
            let bytes: &'static mut [u8] = Box::leak(bytes.to_vec().into_boxed_slice());
            let pointer: *mut [u8] = bytes;
            // SAFETY: the bytes live until `progress` sees the send completed.
            let request = self
                .world
                .process_at_rank(to as Rank)
                .immediate_send(StaticScope, unsafe { &*pointer });
            self.sending.borrow_mut().push(Sending {
                request,
                bytes: pointer,
            });
        }

        fn try_receive(&self) -> Option<(usize, Vec<u8>)> {
            self.progress();
            let probed = self.world.any_process().immediate_matched_probe()?;
            let (bytes, status) = probed.matched_receive_vec::<u8>();
            Some((status.source_rank() as usize, bytes))
        }
    }
}

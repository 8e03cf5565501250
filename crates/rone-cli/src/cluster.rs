//! `rone` launched by `mpirun` (or `srun`), in a build with the `mpi` feature: rank 0
//! runs `rone run` or `rone sweep` as the ordinary binary would, its episodes or runs
//! spread over the ranks ([`rone_mpi`]); the other ranks serve it. A job of one rank,
//! and a binary started without a launcher, run as the ordinary binary.

use crate::{Command, STOPPED, execute, exit_status, say_error, stop_flag};
use rone::run::RunError;
use rone_mpi::sweep::SweepRanksError;
use rone_mpi::transport::Mpi;
use rone_mpi::{MpiError, Transport, quit_all, serve};
use std::process::ExitCode;
use std::sync::atomic::Ordering;
use std::time::Duration;

/// Whether an MPI launcher started this process (Open MPI's mpirun, or a PMI/PMIx
/// launcher such as Slurm's srun): only then is MPI initialized.
pub fn launched_by_mpi() -> bool {
    ["OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE"]
        .iter()
        .any(|name| std::env::var_os(name).is_some())
}

/// Runs `command` as one rank of an MPI job.
pub fn main(command: Command) -> ExitCode {
    let mpi = match Mpi::init() {
        Ok(mpi) => mpi,
        Err(e) => {
            say!("error: cannot start MPI: {e}");
            return ExitCode::FAILURE;
        }
    };
    if mpi.size() == 1 {
        return exit_status(execute(command, None));
    }
    if mpi.rank() > 0 {
        // Rank 0 says what a signal does; under mpirun every rank gets it.
        let stop = match stop_flag(false) {
            Ok(stop) => stop,
            Err(e) => {
                say!("error: rank {}: {e}", mpi.rank());
                mpi.abort(1)
            }
        };
        return match serve(&mpi, Some(stop)) {
            Ok(()) => end(&mpi, ExitCode::SUCCESS),
            Err(e) => {
                say!("error: rank {}: {e}", mpi.rank());
                mpi.abort(1)
            }
        };
    }
    if !matches!(command, Command::Run(_) | Command::Sweep(_)) {
        quit_all(&mpi);
        say!(
            "error: only rone run and rone sweep spread over the ranks of an MPI job; run this \
             command without mpirun"
        );
        return end(&mpi, ExitCode::FAILURE);
    }
    // Under MPI a signal ends the generation at once (see the error it ends with), so
    // the ordinary binary's "stopping at the end of this generation" is not said.
    if let Err(e) = stop_flag(false) {
        quit_all(&mpi);
        say!("error: {e}");
        return end(&mpi, ExitCode::FAILURE);
    }
    let result = execute(command, Some(&mpi));
    let signalled = stop_flag(true).is_ok_and(|stop| stop.load(Ordering::SeqCst));
    match &result {
        // Stopped by a signal midway through a generation, with a checkpoint.
        Err(error) if signalled && interrupted(error) => {
            say!("{error}");
            quit_all(&mpi);
            end(&mpi, ExitCode::from(STOPPED))
        }
        // A rank is lost: ending normally would wait for it; end every rank at once.
        Err(error) if lost_a_rank(error) => {
            say_error(error);
            mpi.abort(1)
        }
        _ => {
            quit_all(&mpi);
            end(&mpi, exit_status(result))
        }
    }
}

/// Ends this rank with `status` once its messages are delivered; if they cannot be (a
/// rank is gone), ends the job at once.
fn end(mpi: &Mpi, status: ExitCode) -> ExitCode {
    if mpi.flush(Duration::from_secs(10)) {
        status
    } else {
        say!(
            "error: rank {}: messages to another rank were not delivered in 10 s; ending the job",
            mpi.rank()
        );
        mpi.abort(1)
    }
}

/// Whether `error` ended a run midway through a generation, with a checkpoint.
fn interrupted(error: &anyhow::Error) -> bool {
    matches!(error.downcast_ref(), Some(RunError::Interrupted { .. }))
}

/// Whether `error` means a rank is gone or cannot be trusted to end when told.
fn lost_a_rank(error: &anyhow::Error) -> bool {
    let broken = |e: &MpiError| matches!(e, MpiError::Silent { .. } | MpiError::Protocol { .. });
    interrupted(error)
        || error.downcast_ref().is_some_and(broken)
        || matches!(error.downcast_ref(), Some(SweepRanksError::Mpi(e)) if broken(e))
}

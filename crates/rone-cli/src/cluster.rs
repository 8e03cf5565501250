//! `rone` launched by `mpirun` (or `srun`), in a build with the `mpi` feature: rank 0
//! runs `rone run` or `rone sweep` as the ordinary binary would, its episodes or runs
//! spread over the ranks ([`rone_mpi`]); the other ranks serve it. A job of one rank,
//! and a binary started without a launcher, run as the ordinary binary.

use crate::{Command, execute, exit_status, say_error, stop_on_signals};
use rone::run::RunError;
use rone_mpi::sweep::SweepRanksError;
use rone_mpi::transport::Mpi;
use rone_mpi::{MpiError, Transport, quit_all, serve};
use std::process::ExitCode;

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
            eprintln!("error: cannot start MPI: {e}");
            return ExitCode::FAILURE;
        }
    };
    if mpi.size() == 1 {
        return exit_status(execute(command, None));
    }
    if mpi.rank() > 0 {
        let stop = match stop_on_signals() {
            Ok(stop) => stop,
            Err(e) => {
                eprintln!("error: rank {}: {e}", mpi.rank());
                mpi.abort(1)
            }
        };
        return match serve(&mpi, Some(stop)) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: rank {}: {e}", mpi.rank());
                mpi.abort(1)
            }
        };
    }
    if !matches!(command, Command::Run(_) | Command::Sweep(_)) {
        quit_all(&mpi);
        eprintln!(
            "error: only rone run and rone sweep spread over the ranks of an MPI job; run this \
             command without mpirun"
        );
        return ExitCode::FAILURE;
    }
    let result = execute(command, Some(&mpi));
    match &result {
        // A rank is lost: ending normally would wait for it; end every rank at once.
        Err(error) if lost_a_rank(error) => {
            say_error(error);
            mpi.abort(1)
        }
        _ => {
            quit_all(&mpi);
            exit_status(result)
        }
    }
}

/// Whether `error` means a rank is gone or cannot be trusted to end when told.
fn lost_a_rank(error: &anyhow::Error) -> bool {
    let broken = |e: &MpiError| matches!(e, MpiError::Silent { .. } | MpiError::Protocol(_));
    matches!(error.downcast_ref(), Some(RunError::Interrupted { .. }))
        || error.downcast_ref().is_some_and(broken)
        || matches!(error.downcast_ref(), Some(SweepRanksError::Mpi(e)) if broken(e))
}

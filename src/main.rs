//! The `riser` command line: parses the arguments, starts the thread pool and runs the
//! command (`cli`); the work is in the library.

mod cli;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    // Under mpirun (a build with `--features mpi`), MPI runs until this is dropped.
    #[cfg(feature = "mpi")]
    let _universe = riser::sim::comm::initialize();
    // Of a distributed run's ranks, rank 0 speaks for all.
    let quiet = riser::sim::comm::launched_rank().is_some_and(|r| r != 0);
    let result = match args.threads {
        Some(0) => Err(cli::CliError::Usage("--threads 0 is invalid: give at least 1".into())),
        // Everything runs inside the pool, so the serial stages run on a worker and no
        // extra thread competes with the workers for the cores.
        threads => match rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build() {
            Ok(pool) => pool.install(|| cli::execute(args)),
            Err(e) => Err(cli::CliError::Argument(format!("cannot start the thread pool: {e}"))),
        },
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            if !quiet && !matches!(error, cli::CliError::Interrupted | cli::CliError::ClosedStdout) {
                eprintln!("error: {error}");
            }
            error.exit_code()
        }
    }
}

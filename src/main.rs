//! The `asad` command-line tool: parses arguments, runs one subcommand of
//! [`cli`], prints its output. Failures print the whole error chain and exit
//! with status 1; usage errors exit with status 2 (from clap); a `learn`
//! stopped by SIGINT or SIGTERM saves a checkpoint and exits with 130 or 143.

mod cli;

use std::io::Write;
use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    // A write past the file size limit (`ulimit -f`) would kill the process
    // with SIGXFSZ: its temporary file left behind, a learned table lost
    // unsaved. Ignored (as Python does), the write fails with EFBIG, and is
    // reported, its temporary removed and a table rescued, as any other
    // failed write.
    // SAFETY: setting a signal's disposition to SIG_IGN, before any thread
    // is started.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(out) => {
            let mut stdout = std::io::stdout().lock();
            match stdout.write_all(out.as_bytes()).and_then(|()| stdout.flush()) {
                Ok(()) => ExitCode::SUCCESS,
                // `asad solve big | head` closes the pipe early: not a failure.
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("error: writing the output: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        // SIGINT/SIGTERM during `learn`: the checkpoint is saved; say how
        // to resume, and exit with 128 + the signal number, as shells do.
        Err(e) if e.is::<cli::Interrupted>() => {
            let i = e.downcast_ref::<cli::Interrupted>().expect("checked");
            eprintln!("{i}");
            ExitCode::from(i.code)
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

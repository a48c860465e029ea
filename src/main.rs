//! `quarter-car`: parse, check, dispatch, and map errors to a message and an exit status.

mod cli;

use clap::Parser;

fn main() -> std::process::ExitCode {
    // Like every Unix tool: `quarter-car info x.mcap | head` ends quietly when head closes the
    // pipe, instead of panicking on the failed write.
    // SAFETY: restoring a signal's default action at start-up, before any thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    init_logging();
    // `--ros-args ... [--]` may stand anywhere after `run`, as in every ROS 2 program.
    let (argv, ros_args) = quarter_car::node::strip_ros_args(std::env::args());
    let args = cli::Cli::parse_from(argv);
    match cli::dispatch(args.command, ros_args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // One line per cause, no backtrace: a message a user can act on. A cause whose text
            // a line above already holds (an error that writes its source inline) is left out.
            let mut shown = e.to_string();
            eprintln!("error: {shown}");
            for cause in e.chain().skip(1).map(|c| c.to_string()) {
                if !shown.contains(cause.as_str()) {
                    eprintln!("  caused by: {cause}");
                    shown.push('\n');
                    shown.push_str(&cause);
                }
            }
            std::process::ExitCode::FAILURE
        }
    }
}

/// Log lines go to stderr through `log`, filtered by `RUST_LOG` (env_logger's syntax, e.g.
/// `RUST_LOG=debug`, `RUST_LOG=quarter_car=warn,rustdds=warn`). Unset, this crate logs from
/// `info` and the other crates not at all: rustdds warns and errs in normal operation (a
/// reader without locators during discovery, leaving a multicast group `lo` lacks at exit),
/// lines of 1-2 kB each. A line reads `[LEVEL] text`, another crate's module before the text.
/// Lines go through the progress bars' [`cli::output::progress::bars`], above any bar being drawn.
fn init_logging() {
    use std::io::Write as _;
    let logger = env_logger::Builder::from_env(
        env_logger::Env::default().default_filter_or("quarter_car=info"),
    )
    .format(|out, record| {
        let target = record.target();
        if target.starts_with("quarter_car") {
            writeln!(out, "[{}] {}", record.level(), record.args())
        } else {
            writeln!(out, "[{}] {target}: {}", record.level(), record.args())
        }
    })
    .build();
    let max_level = logger.filter();
    if indicatif_log_bridge::LogWrapper::new(cli::output::progress::bars().clone(), logger)
        .try_init()
        .is_ok()
    {
        log::set_max_level(max_level);
    }
}

//! `quarter-car completions SHELL`: print a shell completion script for every subcommand and
//! option, generated from the clap definition (clap_complete), so it never falls behind the CLI.
//!
//! ```sh
//! quarter-car completions bash > ~/.local/share/bash-completion/completions/quarter-car
//! quarter-car completions zsh  > ~/.zfunc/_quarter-car      # with fpath+=(~/.zfunc)
//! quarter-car completions fish > ~/.config/fish/completions/quarter-car.fish
//! ```

use std::io::Write as _;

use anyhow::Context as _;
use clap::CommandFactory as _;

/// The program's name, as the shells see it.
const BIN_NAME: &str = "quarter-car";

/// `quarter-car completions`.
#[derive(Debug, Clone, clap::Args)]
#[command(after_help = "Install, for example:\n  \
    bash: quarter-car completions bash > ~/.local/share/bash-completion/completions/quarter-car\n  \
    zsh:  quarter-car completions zsh > ~/.zfunc/_quarter-car   (with fpath+=(~/.zfunc) before compinit)\n  \
    fish: quarter-car completions fish > ~/.config/fish/completions/quarter-car.fish\n  \
    elvish: quarter-car completions elvish >> ~/.config/elvish/rc.elv\n  \
    PowerShell: quarter-car completions powershell >> $PROFILE")]
pub struct CompletionsArgs {
    /// The shell to write the completion script for.
    #[arg(value_enum, value_name = "SHELL")]
    pub shell: clap_complete::Shell,
}

/// Writes the completion script for `args.shell` to stdout.
pub fn run(args: &CompletionsArgs) -> anyhow::Result<()> {
    let mut command = super::Cli::command();
    let mut script = Vec::new();
    clap_complete::generate(args.shell, &mut command, BIN_NAME, &mut script);
    if args.shell == clap_complete::Shell::Bash {
        script = fix_bash_hyphenated_bin(&script);
    }
    let mut stdout = std::io::stdout().lock();
    stdout
        .write_all(&script)
        .and_then(|()| stdout.flush())
        .context("writing the completion script to stdout")
}

/// Works around clap_complete's bash generator (4.6.12, clap-rs/clap#6421) for a bin name
/// with a hyphen: the loop that finds the subcommand sets `cmd` to `quarter__car__subcmd__design`
/// but the case arms are spelt `quarter__subcmd__car__subcmd__design`, so no option of any
/// subcommand ever completes. Spell the arms as the loop does (tests/completions.rs checks it
/// in bash).
fn fix_bash_hyphenated_bin(script: &[u8]) -> Vec<u8> {
    let text = String::from_utf8_lossy(script);
    let wrong = BIN_NAME.replace('-', "__subcmd__");
    let right = BIN_NAME.replace('-', "__");
    text.replace(&wrong, &right).into_bytes()
}

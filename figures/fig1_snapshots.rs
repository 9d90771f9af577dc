//! Binary of the figure `fig1_snapshots`: the figure itself is [`wrinkling::figures::fig1_snapshots`].

fn main() -> std::process::ExitCode {
    wrinkling::figures::main::<wrinkling::figures::fig1_snapshots::Fig>()
}

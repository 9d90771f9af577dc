//! Binary of the figure `fig3a_collapse_regular`: the figure itself is [`wrinkling::figures::fig3a_collapse_regular`].

fn main() -> std::process::ExitCode {
    wrinkling::figures::main::<wrinkling::figures::fig3a_collapse_regular::Fig>()
}

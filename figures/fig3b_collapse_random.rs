//! Binary of the figure `fig3b_collapse_random`: the figure itself is [`wrinkling::figures::fig3b_collapse_random`].

fn main() -> std::process::ExitCode {
    wrinkling::figures::main::<wrinkling::figures::fig3b_collapse_random::Fig>()
}

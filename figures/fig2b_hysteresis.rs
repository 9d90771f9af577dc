//! Binary of the figure `fig2b_hysteresis`: the figure itself is [`wrinkling::figures::fig2b_hysteresis`].

fn main() -> std::process::ExitCode {
    wrinkling::figures::main::<wrinkling::figures::fig2b_hysteresis::Fig>()
}

//! Binary of the figure `figS_crossover`: the figure itself is [`wrinkling::figures::figS_crossover`].

fn main() -> std::process::ExitCode {
    wrinkling::figures::main::<wrinkling::figures::figS_crossover::Fig>()
}

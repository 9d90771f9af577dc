//! Binary of the figure `figB_barrier`: the figure itself is [`wrinkling::figures::figB_barrier`].

fn main() -> std::process::ExitCode {
    wrinkling::figures::main::<wrinkling::figures::figB_barrier::Fig>()
}

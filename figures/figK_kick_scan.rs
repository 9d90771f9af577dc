//! Binary of the figure `figK_kick_scan`: the figure itself is [`wrinkling::figures::figK_kick_scan`].

fn main() -> std::process::ExitCode {
    wrinkling::figures::main::<wrinkling::figures::figK_kick_scan::Fig>()
}

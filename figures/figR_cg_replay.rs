//! Binary of the figure `figR_cg_replay`: the figure itself is [`wrinkling::figures::figR_cg_replay`].

fn main() -> std::process::ExitCode {
    wrinkling::figures::main::<wrinkling::figures::figR_cg_replay::Fig>()
}

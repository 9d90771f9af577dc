//! Binary of the figure `fig2a_critical_shear`: the figure itself is [`wrinkling::figures::fig2a_critical_shear`].

fn main() -> std::process::ExitCode {
    wrinkling::figures::main::<wrinkling::figures::fig2a_critical_shear::Fig>()
}

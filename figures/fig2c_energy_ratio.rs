//! Binary of the figure `fig2c_energy_ratio`: the figure itself is [`wrinkling::figures::fig2c_energy_ratio`].

fn main() -> std::process::ExitCode {
    wrinkling::figures::main::<wrinkling::figures::fig2c_energy_ratio::Fig>()
}

# Reproduction of Mueller & Kierfeld, "Wrinkling of random and regular semiflexible polymer networks".
# `just` lists the recipes.

default:
    @just --list

# Install what the pipeline uses beyond cargo (LAMMPS for the energy cross-check), build.
setup:
    command -v lmp >/dev/null || (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends lammps)
    cargo build --release --all-targets

# The main job as far as it exists today: reference networks and relaxed states in out/.
all: build
    mkdir -p out
    cargo run --release -- network --kind random --eta 47 --seed 1 --out out/random47
    cargo run --release -- network --kind triangular --eta 30 --out out/triangular30
    cargo run --release -- relax --network out/triangular30 --gamma 0.05 --mode planar --lb 2.5e-3 --out out/triangular30-planar
    cargo run --release -- relax --network out/triangular30 --gamma 0.05 --mode wrinkled --perturb sine:1e-3 --lb 2.5e-3 --out out/triangular30-wrinkled

# Build everything optimised.
build:
    cargo build --release --all-targets

# The test suite (the same command CI runs).
test:
    cargo test --release

# Formatting and lints, as CI checks them.
lint:
    cargo fmt --all -- --check
    cargo clippy --release --all-targets -- -D warnings

# Criterion benchmark of one energy/gradient/Hessian evaluation, per term and per network.
bench-energy:
    cargo bench --bench energy

# Generate a network: just network random 47 1 out/net
network kind eta seed out:
    cargo run --release -- network --kind {{kind}} --eta {{eta}} --seed {{seed}} --out {{out}}

# Work-precision benchmark of all solvers on issue 3's problems (a)-(f); long (hours).
bench:
    cargo run --release --bin work_precision -- --out paper

# The same, quick: problems a, c, e, three tolerances, 20 s budget per run.
bench-quick:
    cargo run --release --bin work_precision -- --quick --out paper

# Reproduction of Mueller & Kierfeld, "Wrinkling of random and regular semiflexible polymer networks".
# `just` lists the recipes.

default:
    @just --list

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

# The same, quick: problems a, c, e, three tolerances, 20 s per run (about 1-2 minutes).
bench-quick:
    cargo run --release --bin work_precision -- --quick --out paper

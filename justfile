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

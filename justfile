# Reproduction of Mueller & Kierfeld, "Wrinkling of random and regular semiflexible polymer networks".
# `just` lists the recipes.

default:
    @just --list

# (apt, as root or through sudo, whichever is available; a one-line message without either)
# Install what the main job uses beyond cargo (the plot font), then build its one binary.
setup: (_apt "fonts-dejavu-core" "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf") main

# Installs a Debian package with apt unless `path` exists (a file, or a command on PATH).
_apt package path:
    #!/usr/bin/env bash
    set -euo pipefail
    if [ -e "{{path}}" ] || command -v "{{path}}" >/dev/null 2>&1; then exit 0; fi
    if [ "$(id -u)" -eq 0 ]; then sudo=""
    elif command -v sudo >/dev/null && sudo -n true 2>/dev/null; then sudo="sudo -n"
    elif command -v sudo >/dev/null; then sudo="sudo"
    else echo "installing {{package}} needs root or sudo; install it, then rerun" >&2; exit 2
    fi
    $sudo apt-get update -qq
    $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends {{package}}

# (one run on all cores, then the reproduction report figures/quick/REPORT.md)
# The main job: every figure with the quick preset.
all: main
    ./target/release/wrinkling figures --preset quick

# (one run on all cores, critical path first by paper/task_costs/paper.json, then
# paper/REPORT.md)
# Every figure with the paper preset (figures/paper/, long).
figures: main
    ./target/release/wrinkling figures --preset paper

# (every point of the paper preset's scan and more; the paper report reads its JSON)
# The fuller kick scan of figK_kick_scan (figures/kick/), then paper/REPORT.md.
kick: main
    cargo build --release --bin figK_kick_scan
    ./target/release/figK_kick_scan --preset kick
    ./target/release/wrinkling verify --preset paper

# Every figure with the quick preset (figures/quick/), no report.
figures-quick: main
    ./target/release/wrinkling figures --preset quick --no-report

# Expected wall time of a preset on more cores, from its recorded task costs.
plan preset="paper" cores="2,16,64,256": main
    ./target/release/wrinkling plan --preset {{preset}} --cores {{cores}}

# One figure by its own binary: just fig fig2a_critical_shear [quick|paper]
fig name preset="quick":
    cargo build --release --bin {{name}}
    ./target/release/{{name}} --preset {{preset}}

# The reproduction report of a preset (paper: paper/REPORT.md; quick: figures/quick/REPORT.md).
verify preset="paper": main
    ./target/release/wrinkling verify --preset {{preset}}

# Build the `wrinkling` command line, the one binary the main job and the recipes above run.
main:
    cargo build --release --bin wrinkling

# Build every binary (the `wrinkling` command line and one per figure), optimised.
build:
    cargo build --release --bins

# (LAMMPS serves the energy cross-check of tests/io.rs, skipped where `lmp` is missing.)
# The test suite as CI runs it, after installing LAMMPS and the font with apt.
test: (_apt "lammps" "lmp") (_apt "fonts-dejavu-core" "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf")
    cargo test --release

# `wrinkling slurm` against a real Slurm on this machine: installs slurm-wlm and munge (apt, as
# root or through sudo), starts munged, slurmctld and slurmd by hand in a temporary directory,
# submits the quick preset and compares its figures with a local run (tests/slurm/run.sh).
test-slurm:
    tests/slurm/run.sh

# Submit every figure of a preset to Slurm (see docs/cluster.md); `just slurm quick --dry-run`.
slurm preset="paper" *args: main
    ./target/release/wrinkling slurm --preset {{preset}} {{args}}

# Formatting and lints, as CI checks them.
lint:
    cargo fmt --all -- --check
    cargo clippy --release --all-targets -- -D warnings

# (options: --no-build, --paper, --out FILE; see tools/cost-table.sh)
# Measure what the build, the quick preset and each paper figure cost into docs/costs.md.
cost-table *args:
    tools/cost-table.sh {{args}}

# Criterion benchmark of one energy/gradient/Hessian evaluation, per term and per network.
bench-energy:
    cargo bench --bench energy

# Generate a network: just network random 47 1 out/net
network kind eta seed out:
    cargo run --release -- network --kind {{kind}} --eta {{eta}} --seed {{seed}} --out {{out}}

# (the reference problems (a)-(g) of benches/work_precision.rs, into paper/work_precision.*)
# Work-precision benchmark of all solvers; long (hours).
bench:
    cargo bench --bench work_precision -- --out paper

# The same, quick: problems a, c, e, three tolerances, 20 s budget per run.
bench-quick:
    cargo bench --bench work_precision -- --quick --out paper

# Cost of one relaxation against the cell side (docs/scaling.{md,json,svg}); long.
bench-scaling sides="1.5,3,6":
    cargo bench --bench scaling -- --sides {{sides}} --out docs

# Print a rows.parquet as a table: just rows data/<key>/rows.parquet gamma e_total iterations
rows file *columns:
    cargo run --release -q --example rows -- {{file}} {{columns}}

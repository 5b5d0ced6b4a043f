#!/usr/bin/env bash
# The test command of rbcflow, for a fresh machine as for a developer's:
#   scripts/test.sh [extra arguments passed on to `cargo test --release`]
# 1. makes sure a Python venv at .venv has meshio and numpy (the mesh checks that the
#    Rust tests run use it, found through $RBCFLOW_PYTHON);
# 2. runs the Rust test suite in release mode. Benchmarks are not run here;
# 3. runs the Slurm test (`scripts/slurm-local.sh test`: installs slurm-wlm and munge if
#    missing, starts a single-node Slurm, submits the tiny study of tests/system/slurm.rs through
#    `rbcflow submit`, compares with a local run, stops Slurm; needs root). Skipped with
#    RBCFLOW_SKIP_SLURM=1;
# 4. runs the pipeline's `ci` profile (`rbcflow run --profile ci`), which fails when a check
#    of the paper's conclusions that is expected to hold does not. Its cache is
#    $RBCFLOW_CACHE if set, else .rbcflow-cache (empty on a fresh clone: every case is
#    computed); its figures and report go to figures/ci/ (not committed).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

echo "==> [1/4] Python environment for mesh checks (.venv: meshio, numpy)"
if [ ! -x .venv/bin/python ]; then
    echo "    creating .venv with $(command -v python3)"
    python3 -m venv .venv
fi
if ! .venv/bin/python -c 'import meshio, numpy' >/dev/null 2>&1; then
    echo "    installing meshio and numpy into .venv"
    .venv/bin/python -m pip install --quiet --disable-pip-version-check meshio numpy
fi
.venv/bin/python -c 'import meshio, numpy; print("    meshio", meshio.__version__, "numpy", numpy.__version__)'
export RBCFLOW_PYTHON="$PWD/.venv/bin/python"

echo "==> [2/4] cargo test --release${*:+ $*}"
cargo test --release "$@"

echo "==> [3/4] Slurm: rbcflow submit on a single-node Slurm (scripts/slurm-local.sh test)"
if [ "${RBCFLOW_SKIP_SLURM:-0}" = 1 ]; then
    echo "    skipped (RBCFLOW_SKIP_SLURM=1)"
else
    bash scripts/slurm-local.sh test
fi

echo "==> [4/4] rbcflow run --profile ci"
start=$(date +%s)
cargo run --release --quiet -- run --profile ci --jobs 2
echo "    ci profile: $(( $(date +%s) - start )) s"

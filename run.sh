#!/usr/bin/env bash
# Builds the cavs binaries (release, once; later runs rebuild only what
# changed) and starts a process set with the launcher. Every option is the
# launcher's: ./run.sh --help lists them.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")"

if ! command -v cargo >/dev/null 2>&1; then
    echo "run.sh: cargo not found: install the Rust toolchain (rustup, rustc >= 1.89)" >&2
    exit 1
fi
cargo build --release --workspace --bins
exec target/release/launcher "$@"

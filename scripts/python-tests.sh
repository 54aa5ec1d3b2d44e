#!/usr/bin/env bash
# The Python package's tests: build the wheel (python/, maturin) into a virtual
# environment of its own under target/ and run pytest on python/tests. Nothing
# is installed into the system Python. `.ci/run` runs this after `cargo test`.
#
# The wheel is built with the `dev` profile by default, so it reuses the
# dependencies `cargo test` compiled (opt-level 3 for dependencies, see
# Cargo.toml); DFC_PY_PROFILE=release builds what `pip install ./python` gives
# (the benchmark in docs/python.md needs it). DFC_TEST_PYTHON=/path/to/python
# makes the environment from that interpreter.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TERM_COLOR=never

PY=${DFC_TEST_PYTHON:-python3}
VENV=target/python-venv
REQ=python/requirements-dev.txt
PROFILE=${DFC_PY_PROFILE:-dev}

if ! cmp -s "$REQ" "$VENV/dfc-requirements.txt" || [ ! -x "$VENV/bin/python" ]; then
  echo "making $VENV from $REQ (once)"
  rm -rf "$VENV"
  "$PY" -m venv "$VENV"
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r "$REQ"
  cp "$REQ" "$VENV/dfc-requirements.txt"
fi

start=$(date +%s)
wheels=target/wheels-$PROFILE
rm -rf "$wheels"
# pyo3's build script asks this interpreter for its version and ABI.
export PYO3_PYTHON="$PWD/$VENV/bin/python"
"$VENV/bin/maturin" build --manifest-path python/Cargo.toml --profile "$PROFILE" \
  --out "$wheels" --compatibility linux 2>&1 | grep -v '^\s*Compiling\|^\s*Checking' || true
ls "$wheels"/dfc-*.whl >/dev/null
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps "$wheels"/dfc-*.whl
echo "wheel built and installed in $(( $(date +%s) - start )) s"

echo "== cargo clippy -p dfc-python -- -D warnings"
# With the environment maturin gave cargo: pyo3's build scripts watch it, and
# another one would rebuild pyo3 for clippy and again for the next wheel.
PYO3_CONFIG_FILE=$(ls "$PWD"/target/maturin/pyo3-config-*-abi3.txt | head -1) \
PYO3_BUILD_EXTENSION_MODULE=1 \
PYO3_ENVIRONMENT_SIGNATURE=$("$PYO3_PYTHON" -c 'import struct, sys; print("cpython-%d.%d-%dbit" % (sys.version_info[0], sys.version_info[1], struct.calcsize("P") * 8))') \
PYTHON_SYS_EXECUTABLE="$PYO3_PYTHON" \
  cargo clippy -p dfc-python --all-targets -- -D warnings

# The command-line comparisons run the debug binary `cargo test` built.
cargo build --bin dfc
export DFC_BIN="$PWD/target/debug/dfc"
echo "== pytest python/tests"
"$VENV/bin/python" -m pytest -q python/tests "$@"

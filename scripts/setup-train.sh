#!/usr/bin/env bash
# Puts torch 2.13.0 (the version tch 0.26 / torch-sys 0.26 is built against) and the
# onnx package (for the export tests' onnx.checker) into a
# virtual environment kept outside the clone, in the user's cache directory, so that a
# fresh clone and CI reuse it. Idempotent: a venv that already imports torch 2.13.0 is
# kept as it is. Prints the environment variables that `cargo ... --features train`
# needs; `eval "$(scripts/setup-train.sh --env)"` sets them in the calling shell.
set -euo pipefail

TORCH_VERSION=2.13.0
VENV="${XDG_CACHE_HOME:-$HOME/.cache}/riskrl/venv"
quiet=0
[[ "${1:-}" == "--env" ]] && quiet=1
say() { [[ $quiet == 1 ]] || echo "$@" >&2; }

have_torch() {
    [[ -x "$VENV/bin/python" ]] &&
        [[ "$("$VENV/bin/python" -c 'import torch; print(torch.__version__.split("+")[0])' 2>/dev/null)" == "$TORCH_VERSION" ]]
}

if have_torch; then
    say "torch $TORCH_VERSION already in $VENV"
else
    PYTHON="${PYTHON:-python3}"
    if [[ ! -x "$VENV/bin/python" ]]; then
        say "creating $VENV"
        mkdir -p "$(dirname "$VENV")"
        "$PYTHON" -m venv "$VENV"
    fi
    # PyPI's Linux wheel is the CUDA build (about 4.7 GB with its nvidia-* wheels); it
    # also runs on machines without a GPU.
    say "installing torch==$TORCH_VERSION into $VENV (about 4.7 GB)"
    "$VENV/bin/python" -m pip install --quiet --no-input "torch==$TORCH_VERSION" >&2
    have_torch || { echo "setup-train: torch $TORCH_VERSION does not import from $VENV" >&2; exit 1; }
fi

# The export tests check policy files with onnx.checker (full_check).
ONNX_VERSION=1.23.2
if [[ "$("$VENV/bin/python" -c 'import onnx; print(onnx.__version__)' 2>/dev/null)" != "$ONNX_VERSION" ]]; then
    say "installing onnx==$ONNX_VERSION into $VENV"
    "$VENV/bin/python" -m pip install --quiet --no-input "onnx==$ONNX_VERSION" >&2
fi

# torch-sys reads the libtorch location from this Python when LIBTORCH_USE_PYTORCH=1.
echo "export VIRTUAL_ENV=$VENV"
echo "export PATH=$VENV/bin:\$PATH"
echo "export LIBTORCH_USE_PYTORCH=1"

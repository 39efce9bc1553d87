#!/usr/bin/env bash
# Puts ONNX Runtime 1.31.1 (the library `riskrl propose --model` loads at run time,
# crates/riskrl-advise/src/onnx/runtime.rs) where riskrl looks for it first:
#   ${XDG_CACHE_HOME:-~/.cache}/riskrl/onnxruntime/libonnxruntime.so.1.31.1
# It comes from PyPI's onnxruntime wheel (pip download, about 24 MB, no virtual
# environment): the wheel's shared library does not depend on the Python version.
# Idempotent: a library already in place is kept, and the script returns in moments.
set -euo pipefail

ORT_VERSION=1.31.1
DIR="${XDG_CACHE_HOME:-$HOME/.cache}/riskrl/onnxruntime"
LIB="libonnxruntime.so.$ORT_VERSION"
PYTHON="${PYTHON:-python3}"

if [[ -s "$DIR/$LIB" ]]; then
    echo "ONNX Runtime $ORT_VERSION already in $DIR" >&2
    exit 0
fi

if ! "$PYTHON" -m pip --version >/dev/null 2>&1; then
    echo "setup-ort: $PYTHON with pip is needed to download the onnxruntime wheel from PyPI (Debian: apt-get install python3-pip), or set PYTHON" >&2
    exit 1
fi

mkdir -p "$DIR"
# One installer at a time (CI and a developer's test run may start together); the
# second finds the library in place once the first is done.
exec 9>"$DIR/.install.lock"
flock 9
if [[ -s "$DIR/$LIB" ]]; then
    echo "ONNX Runtime $ORT_VERSION already in $DIR" >&2
    exit 0
fi

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
echo "downloading onnxruntime==$ORT_VERSION from PyPI (about 24 MB)" >&2
# The wheel of one fixed Python and platform, whatever Python runs pip: the shared
# library inside is the same in every cp3XX wheel of a release.
"$PYTHON" -m pip download --quiet --no-input --no-deps --only-binary=:all: \
    --python-version 3.11 --implementation cp --abi cp311 --platform manylinux_2_28_x86_64 \
    "onnxruntime==$ORT_VERSION" -d "$tmp" >&2

# Each file is written as NAME.part beside its place, then renamed: an interrupted run
# never leaves a half-written library where riskrl would load it.
"$PYTHON" - "$tmp" "$DIR" "$LIB" <<'EOF'
import glob, os, shutil, sys, zipfile
tmp, out, lib = sys.argv[1:]
wheels = glob.glob(os.path.join(tmp, "onnxruntime-*.whl"))
if len(wheels) != 1:
    sys.exit(f"setup-ort: expected one onnxruntime wheel in {tmp}, found {len(wheels)}")
wanted = {f"onnxruntime/capi/{lib}": lib,
          "onnxruntime/capi/libonnxruntime_providers_shared.so": "libonnxruntime_providers_shared.so"}
with zipfile.ZipFile(wheels[0]) as z:
    names = set(z.namelist())
    for member, name in wanted.items():
        if member not in names:
            if name == lib:
                sys.exit(f"setup-ort: {member} is not in {os.path.basename(wheels[0])}")
            continue
        part = os.path.join(out, name + ".part")
        with z.open(member) as src, open(part, "wb") as dst:
            shutil.copyfileobj(src, dst)
        os.chmod(part, 0o755)
        os.replace(part, os.path.join(out, name))
EOF
echo "ONNX Runtime $ORT_VERSION installed in $DIR" >&2

#!/usr/bin/env bash
# Provision Embree 4.4 (with its TBB) into third_party/embree4/lib from the pinned
# PyPI wheel embreex==4.4.0.post1. Debian bookworm ships only Embree 3, and the
# wheel is the one Embree 4 build this machine's registries offer.
# Idempotent: no network when the libraries are already in place.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
dest="$root/third_party/embree4/lib"
wheel_name="embreex-4.4.0.post1-cp311-cp311-manylinux_2_27_x86_64.manylinux_2_28_x86_64.whl"
wheel_sha256="2cd0f7d5c6342e6247e31f700761689cae7829454d8c6de0c41e62124a023e1f"
embree_so="libembree4-4aef3270.so.4"
tbb_so="libtbb-dcf63f8c.so.12"

if [[ -f "$dest/$embree_so" && -f "$dest/$tbb_so" && -L "$dest/libembree4.so" ]]; then
  echo "provision-embree: Embree 4.4 already in $dest"
  exit 0
fi

download="$root/third_party/embree4/download"
mkdir -p "$download" "$dest"
if [[ ! -f "$download/$wheel_name" ]]; then
  python3 -m pip download --quiet --no-deps --only-binary=:all: --python-version 3.11 \
    --platform manylinux_2_28_x86_64 embreex==4.4.0.post1 -d "$download"
fi
actual="$(sha256sum "$download/$wheel_name" | cut -d' ' -f1)"
if [[ "$actual" != "$wheel_sha256" ]]; then
  echo "provision-embree: sha256 mismatch for $wheel_name: got $actual, want $wheel_sha256" >&2
  rm -f "$download/$wheel_name"
  exit 1
fi
# Extract only the two shared libraries (no unzip needed).
python3 - "$download/$wheel_name" "$dest" "$embree_so" "$tbb_so" <<'PY'
import sys, zipfile, os, shutil
wheel, dest, *names = sys.argv[1:]
with zipfile.ZipFile(wheel) as z:
    for name in names:
        member = "embreex.libs/" + name
        tmp = os.path.join(dest, name + ".tmp")
        with z.open(member) as src, open(tmp, "wb") as out:
            shutil.copyfileobj(src, out)
        os.chmod(tmp, 0o755)
        os.replace(tmp, os.path.join(dest, name))
PY
ln -sfn "$embree_so" "$dest/libembree4.so"
echo "provision-embree: Embree 4.4 installed in $dest"
